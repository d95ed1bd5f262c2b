# DDS adapters shared by every process: RAII entities, QoS in one place, and the
# conversions between core types and the generated IDL types.
add_library(tessera_dds
  SensorModelCodec.cc
  GridCodec.cc
  DdsContext.cc
  Ros2ScanCodec.cc
  OccupancyGridCodec.cc  # rt/map, rt/map_updates (issue 4)
  MapUpdateCodec.cc  # tessera/map_update (issues 4 and 5)
)
target_link_libraries(tessera_dds PUBLIC tessera_core tessera_idl)
# LaserScan (the ROS 2 input's target type) is a components type.
target_include_directories(tessera_dds PUBLIC ${CMAKE_SOURCE_DIR})
