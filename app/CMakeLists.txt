# The one command users learn: `tessera <role> ...`.
add_executable(tessera
  main.cc
  ShutdownSignal.cc
  ChildProcess.cc
  HeapPrefault.cc
  OptionChecks.cc
  Ros2PoseCli.cc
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
  BenchTfCommand.cc
)
target_link_libraries(tessera PRIVATE tessera_sensors tessera_depth_io tessera_fusion tessera_warp_factory
  tessera_wavelet tessera_worldmap tessera_mapfeed tessera_http tessera_dds tessera_fusion_dds tessera_sensor_dds tessera_bench CLI11::CLI11)

# `tessera bench warp` with the OctoMap comparator row: a program of its own, so that
# `tessera` links no comparator.
add_executable(tessera-bench-octomap
  BenchOctomapMain.cc
  BenchWarpCommand.cc
  OptionChecks.cc
)
target_link_libraries(tessera-bench-octomap PRIVATE tessera_bench tessera_bench_octomap CLI11::CLI11)
