# The one command users learn: `tessera <role> ...`.
find_package(octomap REQUIRED)
add_executable(tessera
  main.cc
  ShutdownSignal.cc
  ChildProcess.cc
  HeapPrefault.cc
  DemoCommand.cc
  LaserCommand.cc
  FusionCommand.cc
  GatewayCommand.cc
  ModelCommand.cc
  DepthCommand.cc
  BenchCommand.cc
  BenchWarpCommand.cc
  BenchWaveletCommand.cc
  BenchWireCommand.cc
  BenchFusionCommand.cc
)
target_include_directories(tessera SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(tessera PRIVATE tessera_sensors tessera_depth_io tessera_fusion tessera_warp_factory
  tessera_wavelet tessera_worldmap tessera_mapfeed tessera_http tessera_dds CLI11::CLI11 ${OCTOMAP_LIBRARIES} opencv_core opencv_imgproc)
