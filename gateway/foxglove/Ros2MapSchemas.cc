#include "gateway/foxglove/Ros2MapSchemas.h"

namespace tessera::foxglove {

namespace {

#define TESSERA_MSG_SEPARATOR "================================================================================\n"

// Quaternion's defaults (w = 1) are ROS 2's own: a parser that reads defaults gets
// the identity, as from the .msg file.
#define TESSERA_MSG_QUATERNION                              \
  TESSERA_MSG_SEPARATOR                                     \
  "MSG: geometry_msgs/Quaternion\n"                         \
  "float64 x 0\n"                                           \
  "float64 y 0\n"                                           \
  "float64 z 0\n"                                           \
  "float64 w 1\n"

#define TESSERA_MSG_HEADER                                  \
  TESSERA_MSG_SEPARATOR                                     \
  "MSG: std_msgs/Header\n"                                  \
  "# Stamp and coordinate frame of the data.\n"             \
  "builtin_interfaces/Time stamp\n"                         \
  "string frame_id\n"                                       \
  TESSERA_MSG_SEPARATOR                                     \
  "MSG: builtin_interfaces/Time\n"                          \
  "int32 sec\n"                                             \
  "uint32 nanosec\n"

}  // namespace

const std::string_view kOccupancyGridSchema =
    "# A 2-D grid map: row-major, cell (0, 0) at info.origin, x first.\n"
    "# Values: occupancy probability in percent (0..100), -1 unknown.\n"
    "std_msgs/Header header\n"
    "MapMetaData info\n"
    "int8[] data\n"
    TESSERA_MSG_HEADER
    TESSERA_MSG_SEPARATOR
    "MSG: nav_msgs/MapMetaData\n"
    "builtin_interfaces/Time map_load_time\n"
    "float32 resolution\n"
    "uint32 width\n"
    "uint32 height\n"
    "geometry_msgs/Pose origin\n"
    TESSERA_MSG_SEPARATOR
    "MSG: geometry_msgs/Pose\n"
    "Point position\n"
    "Quaternion orientation\n"
    TESSERA_MSG_SEPARATOR
    "MSG: geometry_msgs/Point\n"
    "float64 x\n"
    "float64 y\n"
    "float64 z\n"
    TESSERA_MSG_QUATERNION;

const std::string_view kOccupancyGridUpdateSchema =
    "# A rectangle of the last nav_msgs/OccupancyGrid, in its cells.\n"
    "std_msgs/Header header\n"
    "int32 x\n"
    "int32 y\n"
    "uint32 width\n"
    "uint32 height\n"
    "int8[] data\n"
    TESSERA_MSG_HEADER;

const std::string_view kTfMessageSchema =
    "geometry_msgs/TransformStamped[] transforms\n"
    TESSERA_MSG_SEPARATOR
    "MSG: geometry_msgs/TransformStamped\n"
    "# The pose of child_frame_id in header.frame_id.\n"
    "std_msgs/Header header\n"
    "string child_frame_id\n"
    "Transform transform\n"
    TESSERA_MSG_HEADER
    TESSERA_MSG_SEPARATOR
    "MSG: geometry_msgs/Transform\n"
    "Vector3 translation\n"
    "Quaternion rotation\n"
    TESSERA_MSG_SEPARATOR
    "MSG: geometry_msgs/Vector3\n"
    "float64 x\n"
    "float64 y\n"
    "float64 z\n"
    TESSERA_MSG_QUATERNION;

// Loose on purpose: a sensor entry carries what fusion reports (docs/fusion.md),
// and a field fusion adds later must not make the schema lie.
const std::string_view kSensorStatusJsonSchema = R"({
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "tessera/sensor_status",
  "description": "Each sensor as fusion last reported it (the sensors array of the gateway's /api/status).",
  "type": "object",
  "properties": {
    "sensors": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "sensor_id": {"type": "string"},
          "alive": {"type": "boolean"},
          "stale": {"type": "boolean"},
          "samples_fused": {"type": "integer"}
        }
      }
    },
    "sensors_seen": {"type": "integer"},
    "sensors_stale": {"type": "integer"}
  },
  "required": ["sensors"]
})";

#undef TESSERA_MSG_HEADER
#undef TESSERA_MSG_SEPARATOR

}  // namespace tessera::foxglove
