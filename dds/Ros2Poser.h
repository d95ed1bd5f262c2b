#pragma once
// Where a ROS 2 sensor's readings get their poses (`--pose-source`): the transform
// tree (rt/tf + rt/tf_static), odometry (a nav_msgs/Odometry topic for the vehicle, the
// mount from rt/tf_static or an option), or fixed poses for a sensor that never moves.
// Shared by the laser and depth sources: each holds its readings in a PoseWaitQueue
// (tf/PoseWaitQueue.h) and asks lookup() at each reading's header stamp.
#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "core/Expected.h"
#include "core/Pose2.h"
#include "dds/DdsContext.h"
#include "dds/Ros2TransformListener.h"
#include "tf/PoseWaitQueue.h"
#include "tf/SensorPoseLookup.h"
#include "tf/TransformBuffer.h"

namespace tessera {

enum class PoseSource {
  kTf,        // world -> ... -> base_frame -> sensor frame from rt/tf and rt/tf_static
  kOdometry,  // world (the odometry's frame) -> base_frame from odometry; mount from tf_static or fixed
  kFixed,     // fixed_T_world_vehicle and lookup.T_vehicle_sensor, whatever the stamp
};
const char* ToString(PoseSource source);  // "tf", "odom", "fixed"

struct Ros2PoseOptions {
  PoseSource source = PoseSource::kTf;
  // Frames, tilt limit and mount. kFixed uses lookup.T_vehicle_sensor as the mount.
  SensorPoseLookupOptions lookup;
  PoseWaitQueueOptions wait;     // wait_s: how long a reading waits for its transforms
  TransformBufferOptions buffer; // history of each link, frame limit
  std::string tf_topic = kRos2TfTopic;
  std::string tf_static_topic = kRos2TfStaticTopic;
  std::string odometry_topic = kRos2OdometryTopic;
  Pose2 fixed_T_world_vehicle;  // kFixed
  Status validate() const;
};

// What became of the readings that asked for a pose.
struct PoseCounters {
  uint64_t no_transform = 0;  // no pose within the wait, or never (too old, a gap): not published
  uint64_t tilted = 0;        // the sensor leans beyond the limit: not published
  uint64_t late = 0;          // posed only after waiting for their transforms (published)
};

// Waits on `waitset` for news, for `deadline` (a PoseWaitQueue's nextDeadline: a
// reading's wait running out), and at most one second, so that a source loop writes
// its status and sees a stop without news.
void WaitForNewsOrDeadline(dds::WaitSet& waitset, std::optional<std::chrono::steady_clock::time_point> deadline);

class Ros2Poser {
 public:
  // kTf, kOdometry: creates the transform readers. Errors: invalid options, a reader.
  static Expected<std::unique_ptr<Ros2Poser>> Create(DdsContext& ctx, const Ros2PoseOptions& options,
                                                     std::string log_prefix);

  const Ros2PoseOptions& options() const { return o_; }
  // Adds the transform readers' conditions to `waitset` (none for kFixed).
  void attach(dds::WaitSet& waitset);
  // Takes the transforms waiting on the readers.
  void drain();
  // The reading's pose at `stamp_ns` in `sensor_frame` (kFixed: the fixed poses).
  SensorPoseResult lookup(const std::string& sensor_frame, int64_t stamp_ns) const;

  // Counts a reading that found no pose (kNoTransform or kTilted) and says why on
  // stderr, at most one line a second per outcome, with the running count and, when
  // the world frame is not in the tree, the frames the tree has at its root.
  void countFailure(const SensorPoseResult& result);
  void countPosed(bool waited) { c_.late += waited ? 1 : 0; }
  PoseCounters counters() const { return c_; }
  Ros2TransformListenerCounters transformCounters() const;
  // Seconds since the newest transform was taken; none before the first (or kFixed).
  std::optional<double> newestTransformAgeS() const;

 private:
  Ros2Poser(Ros2PoseOptions options, std::string log_prefix);

  Ros2PoseOptions o_;
  std::string log_prefix_;
  TransformBuffer buffer_;
  std::unique_ptr<Ros2TransformListener> listener_;  // null for kFixed
  PoseCounters c_;
  std::chrono::steady_clock::time_point last_no_transform_line_{}, last_tilted_line_{};
};

}  // namespace tessera
