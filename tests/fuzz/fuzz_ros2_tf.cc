// libFuzzer target for what the ROS 2 sources (`tessera laser|depth --source ros2`) do
// with transform bytes from the network: CDR deserialisation of tf2_msgs/TFMessage
// (rt/tf, rt/tf_static) or nav_msgs/Odometry (idl/Ros2Tf.idl, Ros2Odometry.idl), the
// checks of dds/Ros2TfCodec.h, the transform buffer (tf/TransformBuffer.h) and the
// sensor pose lookup (tf/SensorPoseLookup.h) over every frame it took.
// The first byte chooses the type: 0 TFMessage as rt/tf, 1 as rt/tf_static, 2 Odometry;
// the rest is the CDR payload. Beyond "no crash, no sanitizer report" it checks: every
// refusal has a message; taken + refused = the message's transforms; the tree has no
// loop (every parent chain ends within frameCount steps); every transform taken is
// found again, finite and a unit rotation; a sensor pose found is finite with a tilt
// in [0, pi].
//
// Seeds in tests/fuzz/corpus/ros2_tf (written by make_ros2_tf_corpus.cc).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "Ros2OdometryPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "dds/Ros2TfCodec.h"
#include "tf/SensorPoseLookup.h"
#include "tests/fuzz/FuzzCdr.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

void RequireFound(const tessera::TransformBuffer& b, const tessera::StampedTransform& t) {
  auto T = b.lookup(t.parent_frame, t.child_frame, t.stamp_ns);
  if (!T) {
    // A later transform of the same message may have relinked the child, or moved the
    // link's window past this stamp; the lookup says so.
    Require(!T.error().message.empty());
    return;
  }
  Require(T->translation_m.allFinite() && T->rotation.coeffs().allFinite());
  Require(std::abs(T->rotation.norm() - 1.0) < 1e-9);
}

void RequireTree(const tessera::TransformBuffer& b, const std::vector<std::string>& frames) {
  const int n = b.frameCount();
  for (const std::string& f : frames) {
    if (!b.hasFrame(f)) continue;
    std::string at = f;
    int steps = 0;
    for (auto p = b.parentOf(at); p; p = b.parentOf(at)) {
      at = *p;
      Require(++steps <= n);  // a loop would walk forever
    }
    for (const std::string& sensor : frames) {
      tessera::SensorPoseLookupOptions o;
      o.world_frame = at;  // f's root
      o.base_frame = f;
      const auto r = tessera::LookupSensorPose(b, o, sensor, 0);
      if (r.outcome == tessera::PoseOutcome::kNoTransform) {
        Require(!r.message.empty());
        continue;
      }
      Require(r.T_world_vehicle.isFinite() && r.T_vehicle_sensor.isFinite());
      Require(r.tilt_rad >= 0.0 && r.tilt_rad <= M_PI + 1e-12);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2 || size > (1u << 20)) return 0;
  const uint8_t kind = data[0] % 3;
  ++data;
  --size;
  tessera::TransformBufferOptions options;
  options.max_frames = 64;  // small, so that the frame limit is reached too
  tessera::TransformBuffer buffer(options);
  std::vector<std::string> frames;
  if (kind == 2) {
    nav_msgs::msg::dds_::Odometry_ in;
    if (!tessera::fuzz::FromCdr<nav_msgs::msg::dds_::Odometry_PubSubType>(data, size, in)) return 0;
    auto t = tessera::TransformFromRos2Odometry(in);
    if (!t) {
      Require(!t.error().message.empty());
      return 0;
    }
    Require(!t->parent_frame.empty() && !t->child_frame.empty() && t->parent_frame != t->child_frame);
    Require(t->parent_frame.size() <= tessera::kMaxRos2FrameIdBytes);
    auto s = buffer.insert(*t, tessera::LinkKind::kDynamic);
    if (!s) {
      Require(!s.error().message.empty());
      return 0;
    }
    RequireFound(buffer, *t);
    return 0;
  }
  tf2_msgs::msg::dds_::TFMessage_ in;
  if (!tessera::fuzz::FromCdr<tf2_msgs::msg::dds_::TFMessage_PubSubType>(data, size, in)) return 0;
  const auto link = kind == 0 ? tessera::LinkKind::kDynamic : tessera::LinkKind::kStatic;
  const tessera::TfIngestResult r = tessera::IngestTfMessage(in, link, buffer);
  Require(r.taken + r.refused == in.transforms().size());
  Require(r.refused == 0 || !r.first_error.empty());
  Require(buffer.frameCount() <= options.max_frames);
  for (const auto& m : in.transforms()) {
    auto t = tessera::TransformFromRos2(m);
    if (!t) continue;
    if (frames.size() < 16) {
      frames.push_back(t->parent_frame);
      frames.push_back(t->child_frame);
    }
    RequireFound(buffer, *t);
  }
  RequireTree(buffer, frames);
  return 0;
}
