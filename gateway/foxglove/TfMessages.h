#pragma once
// Where the vehicles and sensors are, as tf2_msgs/msg/TFMessage for the Foxglove
// channel /tf (CDR from the generated types of idl/Ros2Tf.idl, with its encapsulation
// header, as rt/tf carries it in ROS 2), so Foxglove's 3D panel draws them over /map.
//
// Frames: "map" (the grid's frame) -> "vehicle/<vehicle_id>" (T_world_vehicle) ->
// "sensor/<sensor_id>" (T_vehicle_sensor = T_world_vehicle^-1 T_world_sensor), from
// the gateway's status (/api/status: `vehicles[]` and `sensors[]` with a pose,
// docs/gateway.md); a sensor with a pose but no vehicle hangs from "map" directly.
// Planar poses: z = 0, the rotation a yaw about z.
#include <string>

#include <nlohmann/json.hpp>

#include "core/Expected.h"
#include "gateway/foxglove/OccupancyGridMessages.h"

namespace tessera::foxglove {

// The transforms of `status` (an /api/status object) stamped `stamp`, child frames of
// `map_frame`; entries without a finite pose are left out. An empty message when
// nothing is posed.
Expected<std::string> TfMessageCdr(const nlohmann::json& status, Ros2Time stamp, const std::string& map_frame);

}  // namespace tessera::foxglove
