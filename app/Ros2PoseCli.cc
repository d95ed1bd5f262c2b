#include "app/Ros2PoseCli.h"

#include <cmath>
#include <map>

#include "app/CliHelp.h"
#include "app/OptionChecks.h"

namespace tessera {

namespace {
const char* const kPoseOptionNames[] = {"--pose-source", "--world-frame", "--base-frame", "--tf-wait-s",
                                        "--tf-history-s", "--max-tilt-deg", "--tf-topic",  "--tf-static-topic",
                                        "--odom-topic",   "--pose",         "--mount"};
}  // namespace

void AddRos2PoseOptions(CLI::App& cmd, Ros2PoseCliOptions& o, const std::string& applies) {
  const std::string a = applies + ": ";
  AddChoiceOption(cmd, "--pose-source", o.pose_source,
                  Choices<PoseSource>{{"tf", PoseSource::kTf}, {"odom", PoseSource::kOdometry}, {"fixed", PoseSource::kFixed}},
                  a + "where poses come from: tf (rt/tf + rt/tf_static), odom (nav_msgs/Odometry for the vehicle; the "
                      "mount from rt/tf_static or --mount) or fixed (--pose/--mount) (default: fixed when --pose is "
                      "given, tf otherwise)");
  cmd.add_option("--world-frame", o.world_frame,
                 a + "the map's frame in the transform tree (odom for a robot without localisation)");
  cmd.add_option("--base-frame", o.base_frame, a + "the vehicle's frame in the transform tree");
  cmd.add_option("--tf-wait-s", o.tf_wait_s,
                 a + "how long a reading waits for the transforms of its stamp (s); then it is counted "
                     "no_transform")
      ->check(FiniteIn(0.0, 60.0));
  cmd.add_option("--tf-history-s", o.tf_history_s, a + "how long each moving link keeps its transforms (s)")
      ->check(FiniteIn(0.01, 3600.0));
  cmd.add_option("--max-tilt-deg", o.max_tilt_deg,
                 a + "a sensor leaning more than this from vertical measures no horizontal plane: its readings are "
                     "refused and counted tilted (degrees)")
      ->check(FiniteIn(0.0, 90.0));
  cmd.add_option("--tf-topic", o.tf_topic, a + "DDS topic of the moving transforms (ROS 2 /tf is rt/tf)");
  cmd.add_option("--tf-static-topic", o.tf_static_topic, a + "DDS topic of the static transforms");
  cmd.add_option("--odom-topic", o.odom_topic, a + "odom: DDS topic of nav_msgs/Odometry (ROS 2 /odom is rt/odom)");
  // Poses within 10,000 km (and radians of the same magnitude, which are harmless).
  cmd.add_option("--pose", o.pose_world_vehicle, a + "fixed vehicle pose in the world: x_m y_m yaw_rad (default: none)")
      ->expected(3)
      ->default_str("")
      ->check(FiniteIn(-1e7, 1e7));
  cmd.add_option("--mount", o.mount_vehicle_sensor, a + "sensor mount on the vehicle: x_m y_m yaw_rad (default: none)")
      ->expected(3)
      ->default_str("")
      ->check(FiniteIn(-1e7, 1e7));
}

bool AnyRos2PoseOptionGiven(const CLI::App& cmd) {
  for (const char* name : kPoseOptionNames)
    if (cmd.count(name) > 0) return true;
  return false;
}

Expected<Ros2PoseOptions> ToRos2PoseOptions(const Ros2PoseCliOptions& c) {
  const bool pose_given = !c.pose_world_vehicle.empty();
  const bool mount_given = !c.mount_vehicle_sensor.empty();
  const PoseSource source = c.pose_source.value_or(pose_given ? PoseSource::kFixed : PoseSource::kTf);
  if (pose_given && source != PoseSource::kFixed)
    return MakeError(ErrorKind::kInvalidArgument,
                     std::string("--pose applies to --pose-source fixed only (with ") + ToString(source) +
                         " the vehicle pose comes from the robot)");
  if (mount_given && source == PoseSource::kTf)
    return MakeError(ErrorKind::kInvalidArgument,
                     "--mount applies to --pose-source odom or fixed (with tf the mount comes from the tree)");
  const auto pose2 = [](const std::vector<double>& v) {
    return v.empty() ? Pose2{} : Pose2{v[0], v[1], v[2]};
  };
  Ros2PoseOptions o;
  o.source = source;
  o.lookup.world_frame = c.world_frame;
  o.lookup.base_frame = c.base_frame;
  o.lookup.max_tilt_rad = c.max_tilt_deg * M_PI / 180.0;
  o.lookup.mount = source == PoseSource::kTf || (source == PoseSource::kOdometry && !mount_given)
                       ? MountSource::kTransforms
                       : MountSource::kFixed;
  o.lookup.T_vehicle_sensor = pose2(c.mount_vehicle_sensor);
  o.wait.wait_s = c.tf_wait_s;
  o.buffer.history.history_s = c.tf_history_s;
  o.tf_topic = c.tf_topic;
  o.tf_static_topic = c.tf_static_topic;
  o.odometry_topic = c.odom_topic;
  o.fixed_T_world_vehicle = pose2(c.pose_world_vehicle);
  if (auto s = o.validate(); !s) return s.error();
  return o;
}

}  // namespace tessera
