# The one command users learn: `tessera <role> ...`.
add_executable(tessera
  main.cc
  ShutdownSignal.cc
  ChildProcess.cc
  DemoCommand.cc
  LaserCommand.cc
  FusionCommand.cc
  GatewayCommand.cc
  ModelCommand.cc
)
target_link_libraries(tessera PRIVATE tessera_sensors tessera_fusion tessera_http tessera_dds CLI11::CLI11)
