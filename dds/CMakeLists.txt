# DDS adapters shared by every process: RAII entities, QoS in one place, and the
# conversions between core types and the generated IDL types.
add_library(tessera_dds
  SensorModelCodec.cc
  GridCodec.cc
  DdsContext.cc
)
target_link_libraries(tessera_dds PUBLIC tessera_core tessera_idl)
