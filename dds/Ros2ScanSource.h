#pragma once
// `tessera laser --source ros2`: every sensor_msgs/LaserScan on a ROS 2 topic becomes
// one model. LaserScan has no pose, so the vehicle pose and the mount are options
// (a tf listener is future work).
#include <cstdint>
#include <stop_token>
#include <string>

#include "components/LaserPipeline.h"
#include "core/Expected.h"
#include "core/Pose2.h"
#include "dds/DdsContext.h"

namespace tessera {

struct Ros2ScanSourceOptions {
  std::string topic = kRos2ScanTopic;  // ROS 2 /scan is rt/scan
  Pose2 T_world_vehicle;
  Pose2 T_vehicle_sensor;
  int64_t max_scans = 0;  // published scans; 0: no limit
};

// Runs until a stop or max_scans. A scan that fails validation (dds/Ros2ScanCodec.h)
// or deserialization is reported, counted and skipped. Errors: the reader could not
// be created.
Status RunRos2ScanSource(DdsContext& ctx, const Ros2ScanSourceOptions& options, LaserPipeline& pipeline,
                         std::stop_token stop);

}  // namespace tessera
