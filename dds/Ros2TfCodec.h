#pragma once
// ROS 2 transforms off the wire -> the transform buffer's StampedTransform, checked:
// geometry_msgs/TransformStamped (rt/tf, rt/tf_static: tf2_msgs/TFMessage) and
// nav_msgs/Odometry (the pose of child_frame_id in header.frame_id). The rotation is
// judged by the buffer (MakeTransform3: NaN and non-unit quaternions refused).
#include <cstdint>
#include <string>

#include "Ros2Odometry.h"
#include "Ros2Tf.h"
#include "core/Expected.h"
#include "tf/TransformBuffer.h"

namespace tessera {

// Frame names longer than this are refused: they come off the network and are kept.
inline constexpr size_t kMaxRos2FrameIdBytes = 256;

// A TFMessage holds at most this many transforms; a longer one is refused whole
// (tf2_ros publishers send one per frame of the robot, tens to hundreds).
inline constexpr size_t kMaxTransformsPerTfMessage = 10000;

// Refuses (with the field in the message): an invalid builtin_interfaces/Time (sec < 0,
// nanosec >= 1e9); an empty parent or child frame, one longer than
// kMaxRos2FrameIdBytes or with control characters; a child equal to its parent;
// a non-finite translation. One leading '/' is dropped from frame names, as tf2 does
// (ROS 1 names).
Expected<StampedTransform> TransformFromRos2(const geometry_msgs::msg::dds_::TransformStamped_& in);

// The vehicle pose an Odometry message carries, as the transform
// header.frame_id -> child_frame_id, checked as above.
Expected<StampedTransform> TransformFromRos2Odometry(const nav_msgs::msg::dds_::Odometry_& in);

struct TfIngestResult {
  uint64_t taken = 0;    // inserted into the buffer
  uint64_t refused = 0;  // refused by the checks above or by the buffer
  std::string first_error;  // the first refusal's reason, for one log line per message
};

// Every transform of one TFMessage into `buffer` as `kind`. A bad transform is refused
// alone: the others of the message are taken. A message of more than
// kMaxTransformsPerTfMessage transforms is refused whole.
TfIngestResult IngestTfMessage(const tf2_msgs::msg::dds_::TFMessage_& message, LinkKind kind, TransformBuffer& buffer);

}  // namespace tessera
