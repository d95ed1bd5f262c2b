#pragma once
// The schemas the gateway's Foxglove channels advertise (gateway/foxglove/
// FoxgloveProtocol.h): the ROS 2 message definitions of nav_msgs/msg/OccupancyGrid
// and map_msgs/msg/OccupancyGridUpdate with every type they use, concatenated as
// rosbag2 and MCAP store a "ros2msg" schema (the type's own fields first, then
// one "====...\nMSG: pkg/Type\n" section per dependency), so a client decodes the
// CDR with no ROS installation; and the JSON schema of the sensor status channel.
// The field lists are those of ROS 2's .msg files, in their order: the CDR the
// gateway sends (idl/Ros2OccupancyGrid.idl) follows them field by field.
#include <string_view>

namespace tessera::foxglove {

extern const std::string_view kOccupancyGridSchema;        // nav_msgs/msg/OccupancyGrid
extern const std::string_view kOccupancyGridUpdateSchema;  // map_msgs/msg/OccupancyGridUpdate
extern const std::string_view kSensorStatusJsonSchema;     // tessera/sensor_status (JSON Schema)
extern const std::string_view kTfMessageSchema;            // tf2_msgs/msg/TFMessage

}  // namespace tessera::foxglove
