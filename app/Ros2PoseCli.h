#pragma once
// The pose options of the ROS 2 sources (`tessera laser --source ros2`, `tessera depth
// --source ros2`), mapped onto dds/Ros2Poser.h's Ros2PoseOptions: where poses come
// from (--pose-source tf|odom|fixed), the frames, the wait for transforms, the tilt
// limit, and the fixed poses of a sensor that never moves.
#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "dds/Ros2Poser.h"

namespace tessera {

struct Ros2PoseCliOptions {
  std::optional<PoseSource> pose_source;  // unset: fixed when --pose is given, tf otherwise
  std::string world_frame = "map";
  std::string base_frame = "base_link";
  double tf_wait_s = 0.2;
  double tf_history_s = 10.0;
  double max_tilt_deg = 2.0;
  std::string tf_topic = kRos2TfTopic;
  std::string tf_static_topic = kRos2TfStaticTopic;
  std::string odom_topic = kRos2OdometryTopic;
  std::vector<double> pose_world_vehicle;    // --pose x_m y_m yaw_rad (empty: not given)
  std::vector<double> mount_vehicle_sensor;  // --mount x_m y_m yaw_rad (empty: not given)
};

// Adds the options to `cmd`; `applies` (e.g. "ros2") prefixes each help line.
void AddRos2PoseOptions(CLI::App& cmd, Ros2PoseCliOptions& options, const std::string& applies);

// Whether any of the options was given on the command line (for commands whose other
// sources take none of them).
bool AnyRos2PoseOptionGiven(const CLI::App& cmd);

// The poser's options. Refused: --pose with --pose-source tf or odom (the pose comes
// from the robot), --mount with --pose-source tf (the mount comes from the tree).
Expected<Ros2PoseOptions> ToRos2PoseOptions(const Ros2PoseCliOptions& options);

}  // namespace tessera
