# DDS adapters shared by every process: RAII entities, QoS in one place, and the
# conversions between core types and the generated IDL types.
add_library(tessera_dds
  SensorModelCodec.cc
  GridCodec.cc
  DdsContext.cc
  Ros2ScanCodec.cc
  Ros2ImageCodec.cc  # sensor_msgs/Image, CameraInfo (depth cameras)
  OccupancyGridCodec.cc  # rt/map, rt/map_updates
  MapUpdateCodec.cc  # tessera/map_update
  SensorIdentity.cc  # which sensor ids a writer may write (DDS Security)
  Ros2TfCodec.cc  # rt/tf, rt/tf_static, nav_msgs/Odometry -> the transform buffer
)
target_link_libraries(tessera_dds PUBLIC tessera_core tessera_tf tessera_idl)
# LaserScan (the ROS 2 input's target type) is a components type.
target_include_directories(tessera_dds PUBLIC ${CMAKE_SOURCE_DIR})

# The content filter that gives each fusion shard only the models that can touch its
# chunks (dds/ShardModelFilter.h).
add_library(tessera_shard_filter ShardModelFilter.cc)
target_link_libraries(tessera_shard_filter PUBLIC tessera_dds tessera_fusion)

# The sensor processes' DDS side: the tessera/sensor_model writer they share, and
# the ROS 2 LaserScan source.
add_library(tessera_sensor_dds
  SensorModelPublisher.cc
  SensorConnection.cc  # the participant and writer, made again when security never authenticated them
  SourceStatusPublisher.cc  # tessera/source_status
  Ros2ScanSource.cc
  Ros2TransformListener.cc
  Ros2Poser.cc
  Ros2DepthSource.cc  # sensor_msgs/Image + CameraInfo (depth cameras)
)
target_link_libraries(tessera_sensor_dds PUBLIC tessera_dds tessera_sensors)

# The fusion service's DDS adapter: its reader, liveliness listener and publishers.
add_library(tessera_fusion_dds
  FusionNode.cc
  FusionModelReader.cc
  FusionLivelinessListener.cc
  WriterIdentityListener.cc
  FusionDiscoveryListener.cc  # sensor model writers' vehicles (USER_DATA)
  FusionSourceStatusReader.cc  # tessera/source_status
  FusionWireDecoder.cc
  FusionPublisher.cc
)
target_link_libraries(tessera_fusion_dds PUBLIC tessera_dds tessera_fusion_service tessera_shard_filter)
