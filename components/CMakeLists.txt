# Sensor mathematics and input parsing: pure (core + standard library).
add_library(tessera_sensors
  CarmenLogReader.cc
  SimWorld.cc
  SimulatedLaser.cc
  DiracModel.cc
  TelemetricModel.cc
)
target_link_libraries(tessera_sensors PUBLIC tessera_core ZLIB::ZLIB)
