// Bad-input matrix, rows "rt/tf, rt/tf_static" (tf2_msgs/TFMessage) and "nav_msgs/Odometry"
// (dds/Ros2TfCodec -> tf/TransformBuffer, docs/reliability.md). A bad transform is
// refused alone and counted (TfIngestResult, the buffer's stats; the laser's
// Ros2TransformListener counts them in transforms_refused); the tree keeps what it had,
// so a scan is posed only by transforms that were taken.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "Ros2OdometryPubSubTypes.h"
#include "Ros2TfPubSubTypes.h"
#include "dds/Ros2TfCodec.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::ExpectTruncatedPayloadsRefused;
using reliability::FailsWith;
using Stamped = geometry_msgs::msg::dds_::TransformStamped_;

constexpr int64_t kS = 1000000000;

Stamped Good(const std::string& parent = "odom", const std::string& child = "base_link", int32_t sec = 100) {
  Stamped t;
  t.header().stamp().sec(sec);
  t.header().frame_id(parent);
  t.child_frame_id(child);
  t.transform().translation().x(1.0);
  t.transform().rotation().w(1.0);
  return t;
}

tf2_msgs::msg::dds_::TFMessage_ Message(std::vector<Stamped> transforms) {
  tf2_msgs::msg::dds_::TFMessage_ m;
  m.transforms(std::move(transforms));
  return m;
}

TEST(BadInput, Ros2Tf_Truncated) {
  ExpectTruncatedPayloadsRefused<tf2_msgs::msg::dds_::TFMessage_PubSubType>(
      Message({Good(), Good("base_link", "laser")}), {0, 3, 4, 8, 12, 20});
  nav_msgs::msg::dds_::Odometry_ o;
  o.header().frame_id("odom");
  o.child_frame_id("base_link");
  ExpectTruncatedPayloadsRefused<nav_msgs::msg::dds_::Odometry_PubSubType>(o, {0, 4, 10, 30});
}

TEST(BadInput, Ros2Tf_Oversized) {
  // A frame name longer than kMaxRos2FrameIdBytes, and a message of too many transforms.
  EXPECT_TRUE(FailsWith(TransformFromRos2(Good("odom", std::string(kMaxRos2FrameIdBytes + 1, 'x'))),
                        ErrorKind::kOutOfRange, "child_frame_id is 257 bytes"));
  TransformBuffer b;
  std::vector<Stamped> many(kMaxTransformsPerTfMessage + 1, Good());
  const TfIngestResult r = IngestTfMessage(Message(std::move(many)), LinkKind::kDynamic, b);
  EXPECT_EQ(r.taken, 0u);
  EXPECT_NE(r.first_error.find("the whole message is refused"), std::string::npos) << r.first_error;
  // Frames beyond the buffer's limit are refused and counted; the frames taken stay.
  TransformBufferOptions small;
  small.max_frames = 3;
  TransformBuffer limited(small);
  const TfIngestResult l = IngestTfMessage(
      Message({Good("map", "odom"), Good("odom", "base_link"), Good("base_link", "laser")}), LinkKind::kStatic, limited);
  EXPECT_EQ(l.taken, 2u);
  EXPECT_EQ(l.refused, 1u);
  EXPECT_EQ(limited.stats().refused_frame_limit, 1u);
  EXPECT_TRUE(limited.lookup("map", "base_link", 100 * kS).ok());
}

TEST(BadInput, Ros2Tf_NaN) {
  TransformBuffer b;
  Stamped nan_q = Good(), nan_t = Good(), inf_t = Good(), zero_q = Good(), long_q = Good();
  nan_q.transform().rotation().x(std::numeric_limits<double>::quiet_NaN());
  nan_t.transform().translation().y(std::numeric_limits<double>::quiet_NaN());
  inf_t.transform().translation().z(std::numeric_limits<double>::infinity());
  zero_q.transform().rotation().w(0.0);  // the zero quaternion: no rotation at all
  long_q.transform().rotation().w(1.2);  // |q|^2 = 1.44: not a rotation (tf2 refuses it too)
  const TfIngestResult r =
      IngestTfMessage(Message({nan_q, nan_t, inf_t, zero_q, long_q}), LinkKind::kDynamic, b);
  EXPECT_EQ(r.taken, 0u);
  EXPECT_EQ(r.refused, 5u);
  EXPECT_EQ(b.frameCount(), 0) << "a refused transform left a frame behind";
  // A quaternion a float computation left slightly off unit is taken, normalised.
  Stamped near = Good();
  near.transform().rotation().w(1.001);
  EXPECT_EQ(IngestTfMessage(Message({near}), LinkKind::kDynamic, b).taken, 1u);
  auto T = b.lookup("odom", "base_link", 100 * kS);
  ASSERT_TRUE(T.ok());
  EXPECT_NEAR(T->rotation.norm(), 1.0, 1e-15);
  // Odometry: the same checks on its pose.
  nav_msgs::msg::dds_::Odometry_ o;
  o.header().frame_id("odom");
  o.child_frame_id("base_link");
  o.pose().pose().position().x(std::numeric_limits<double>::quiet_NaN());
  o.pose().pose().orientation().w(1.0);
  EXPECT_TRUE(FailsWith(TransformFromRos2Odometry(o), ErrorKind::kInvalidArgument, "translation is not finite"));
}

TEST(BadInput, Ros2Tf_Negative) {
  Stamped t = Good();
  t.header().stamp().sec(-5);
  EXPECT_TRUE(FailsWith(TransformFromRos2(t), ErrorKind::kOutOfRange, "not a time"));
  // Negative coordinates are positions like any other.
  Stamped behind = Good();
  behind.transform().translation().x(-3.0);
  EXPECT_TRUE(TransformFromRos2(behind).ok());
}

TEST(BadInput, Ros2Tf_InconsistentSizes) {
  // A TFMessage has no sizes that must agree; what must agree is the tree: a frame that
  // is its own parent, and a link that would close a loop, are refused and the tree
  // stays as it was.
  EXPECT_TRUE(FailsWith(TransformFromRos2(Good("odom", "odom")), ErrorKind::kInconsistent, "its own parent"));
  EXPECT_TRUE(FailsWith(TransformFromRos2(Good("/odom", "odom")), ErrorKind::kInconsistent, "its own parent"));
  TransformBuffer b;
  const TfIngestResult r = IngestTfMessage(
      Message({Good("map", "odom"), Good("odom", "base_link"), Good("base_link", "map")}), LinkKind::kDynamic, b);
  EXPECT_EQ(r.taken, 2u);
  EXPECT_EQ(b.stats().refused_loop, 1u);
  EXPECT_EQ(b.parentOf("map"), std::nullopt);
  EXPECT_TRUE(b.lookup("map", "base_link", 100 * kS).ok());
}

TEST(BadInput, Ros2Tf_DuplicateOrOutOfOrder) {
  // ROS 2 transforms carry no sequence number: order is the stamp. Out-of-order samples
  // are kept in stamp order, a repeated stamp replaces (a correction), one older than the
  // link's history is refused.
  TransformBuffer b;
  // 0.4 s apart: within the 0.5 s gap limit.
  Stamped late = Good("odom", "base_link", 100), early = Good("odom", "base_link", 100);
  late.header().stamp().nanosec(400000000u);
  late.transform().translation().x(3.0);
  ASSERT_EQ(IngestTfMessage(Message({late, early}), LinkKind::kDynamic, b).taken, 2u);
  auto mid = b.lookup("odom", "base_link", 100 * kS + kS / 5);
  ASSERT_TRUE(mid.ok());
  EXPECT_NEAR(mid->translation_m.x(), 2.0, 1e-12);  // halfway between 1 and 3
  Stamped again = late;
  again.transform().translation().x(5.0);
  ASSERT_EQ(IngestTfMessage(Message({again}), LinkKind::kDynamic, b).taken, 1u);
  EXPECT_EQ(b.stats().replaced_same_stamp, 1u);
  const TfIngestResult old = IngestTfMessage(Message({Good("odom", "base_link", 50)}), LinkKind::kDynamic, b);
  EXPECT_EQ(old.refused, 1u);
  EXPECT_EQ(b.stats().refused_too_old, 1u);
}

TEST(BadInput, Ros2Tf_Timestamps) {
  // A stamp far in the future is taken (a robot's clock is its own), but it moves the
  // link's window: lookups at the robot's real stamps then fail as too old and are
  // counted, never extrapolated. nanosec out of range is no time at all.
  Stamped bad_ns = Good();
  bad_ns.header().stamp().nanosec(1000000000u);
  EXPECT_TRUE(FailsWith(TransformFromRos2(bad_ns), ErrorKind::kOutOfRange, "not a time"));
  TransformBuffer b;
  ASSERT_EQ(IngestTfMessage(Message({Good("odom", "base_link", 100)}), LinkKind::kDynamic, b).taken, 1u);
  ASSERT_EQ(IngestTfMessage(Message({Good("odom", "base_link", 2'000'000'000)}), LinkKind::kDynamic, b).taken, 1u);
  LookupFailure why = LookupFailure::kUnknownFrame;
  EXPECT_FALSE(b.lookup("odom", "base_link", 100 * kS, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
}

}  // namespace
}  // namespace tessera
