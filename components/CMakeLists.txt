# Sensor mathematics, input parsing and the sensor processes' loops: pure (core +
# standard library); models leave through SensorModelSink (dds/ implements it).
add_library(tessera_sensors
  CarmenFieldParser.cc
  CarmenLine.cc
  GzipLineStream.cc
  CarmenNoReturnSentinel.cc
  CarmenLogReader.cc
  SimWorld.cc
  SimulatedLaser.cc
  DiracModel.cc
  TelemetricModel.cc
  TelemetricScanModel.cc
  DepthScan.cc
  KinectModel.cc
  DepthFramePipeline.cc
  LaserModelBuilder.cc
  LaserPipeline.cc
  SimLaserSource.cc
  CarmenLogReplay.cc
)

# Depth image files (PNG via OpenCV, raw Kinect PGM): an adapter over the pure depth
# code, and the depth process's frame loop over them.
add_library(tessera_depth_io
  DepthImageIo.cc
  DepthSequence.cc
  DepthFrameReplay.cc
)
target_link_libraries(tessera_depth_io PUBLIC tessera_sensors opencv_core opencv_imgcodecs)
target_link_libraries(tessera_sensors PUBLIC tessera_core ZLIB::ZLIB)
