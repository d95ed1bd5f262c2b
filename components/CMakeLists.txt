# Sensor mathematics and input parsing: pure (core + standard library).
add_library(tessera_sensors
  CarmenLogReader.cc
  SimWorld.cc
  SimulatedLaser.cc
  DiracModel.cc
  TelemetricModel.cc
  TelemetricScanModel.cc
  DepthScan.cc
  KinectModel.cc
)

# Depth image files (PNG via OpenCV, raw Kinect PGM): an adapter over the pure depth code.
add_library(tessera_depth_io
  DepthImageIo.cc
)
target_link_libraries(tessera_depth_io PUBLIC tessera_sensors opencv_core opencv_imgcodecs)
target_link_libraries(tessera_sensors PUBLIC tessera_core ZLIB::ZLIB)
