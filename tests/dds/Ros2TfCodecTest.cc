#include "dds/Ros2TfCodec.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

constexpr int64_t kS = 1000000000;

geometry_msgs::msg::dds_::TransformStamped_ Stamped(const std::string& parent, const std::string& child, int32_t sec,
                                                     double x_m, double yaw_rad) {
  geometry_msgs::msg::dds_::TransformStamped_ t;
  t.header().frame_id(parent);
  t.header().stamp().sec(sec);
  t.header().stamp().nanosec(250000000u);
  t.child_frame_id(child);
  t.transform().translation().x(x_m);
  t.transform().rotation().z(std::sin(yaw_rad / 2));
  t.transform().rotation().w(std::cos(yaw_rad / 2));
  return t;
}

TEST(Ros2TfCodec, ATransformStampedBecomesTheBuffersTransform) {
  auto t = TransformFromRos2(Stamped("odom", "base_link", 7, 1.5, M_PI / 2));
  ASSERT_TRUE(t.ok()) << t.error().ToString();
  EXPECT_EQ(t->parent_frame, "odom");
  EXPECT_EQ(t->child_frame, "base_link");
  EXPECT_EQ(t->stamp_ns, 7 * kS + 250000000);
  EXPECT_EQ(t->T_parent_child.translation_m.x(), 1.5);
  EXPECT_NEAR(t->T_parent_child.rotation.z(), std::sin(M_PI / 4), 1e-15);
}

TEST(Ros2TfCodec, ALeadingSlashIsDroppedAsTf2Does) {
  auto t = TransformFromRos2(Stamped("/odom", "/base_link", 1, 0, 0));
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->parent_frame, "odom");
  EXPECT_EQ(t->child_frame, "base_link");
}

TEST(Ros2TfCodec, BadFramesStampsAndTranslationsAreRefusedNamingTheField) {
  struct Case {
    geometry_msgs::msg::dds_::TransformStamped_ t;
    std::string expected;
  };
  std::vector<Case> cases;
  cases.push_back({Stamped("", "base_link", 1, 0, 0), "header.frame_id is empty"});
  cases.push_back({Stamped("odom", "/", 1, 0, 0), "child_frame_id is empty"});
  cases.push_back({Stamped("odom", std::string(300, 'f'), 1, 0, 0), "child_frame_id is 300 bytes"});
  cases.push_back({Stamped("odom", "base\nlink", 1, 0, 0), "control character"});
  cases.push_back({Stamped("odom", "odom", 1, 0, 0), "its own parent"});
  cases.push_back({Stamped("odom", "base_link", -1, 0, 0), "not a time"});
  cases.push_back({Stamped("odom", "base_link", 1, NAN, 0), "translation is not finite"});
  cases.push_back({Stamped("odom", "base_link", 1, INFINITY, 0), "translation is not finite"});
  auto bad_ns = Stamped("odom", "base_link", 1, 0, 0);
  bad_ns.header().stamp().nanosec(1000000000u);
  cases.push_back({bad_ns, "not a time"});
  for (const Case& c : cases) {
    auto t = TransformFromRos2(c.t);
    ASSERT_FALSE(t.ok()) << c.expected;
    EXPECT_NE(t.error().message.find(c.expected), std::string::npos) << t.error().message;
  }
}

TEST(Ros2TfCodec, OdometryIsTheVehiclesLinkFromItsFrame) {
  nav_msgs::msg::dds_::Odometry_ o;
  o.header().frame_id("odom");
  o.header().stamp().sec(3);
  o.child_frame_id("base_footprint");
  o.pose().pose().position().x(2.0);
  o.pose().pose().position().y(-1.0);
  o.pose().pose().orientation().w(1.0);
  auto t = TransformFromRos2Odometry(o);
  ASSERT_TRUE(t.ok()) << t.error().ToString();
  EXPECT_EQ(t->parent_frame, "odom");
  EXPECT_EQ(t->child_frame, "base_footprint");
  EXPECT_EQ(t->stamp_ns, 3 * kS);
  EXPECT_EQ(t->T_parent_child.translation_m.y(), -1.0);
  o.child_frame_id("");
  EXPECT_FALSE(TransformFromRos2Odometry(o).ok());
}

TEST(Ros2TfCodec, AMessageTakesItsGoodTransformsAndCountsItsBadOnes) {
  tf2_msgs::msg::dds_::TFMessage_ m;
  m.transforms().push_back(Stamped("map", "odom", 1, 0, 0));
  auto nan_q = Stamped("odom", "base_link", 1, 0, 0);
  nan_q.transform().rotation().w(NAN);
  m.transforms().push_back(nan_q);
  auto long_q = Stamped("odom", "base_link", 1, 0, 0);
  long_q.transform().rotation().w(2.0);  // |q|^2 = 4: not a rotation
  m.transforms().push_back(long_q);
  m.transforms().push_back(Stamped("odom", "map", 1, 0, 0));  // would close map -> odom -> map
  m.transforms().push_back(Stamped("base_link", "laser", 1, 0.2, 0));
  TransformBuffer b;
  const TfIngestResult r = IngestTfMessage(m, LinkKind::kDynamic, b);
  EXPECT_EQ(r.taken, 2u);
  EXPECT_EQ(r.refused, 3u);
  EXPECT_FALSE(r.first_error.empty());
  EXPECT_TRUE(b.hasFrame("laser"));
  EXPECT_EQ(b.parentOf("odom"), std::optional<std::string>("map"));  // the loop was not made
  EXPECT_EQ(b.stats().refused_loop, 1u);
  EXPECT_EQ(b.stats().refused_invalid, 2u);
}

TEST(Ros2TfCodec, AnOversizedMessageIsRefusedWhole) {
  tf2_msgs::msg::dds_::TFMessage_ m;
  m.transforms().resize(kMaxTransformsPerTfMessage + 1, Stamped("map", "odom", 1, 0, 0));
  TransformBuffer b;
  const TfIngestResult r = IngestTfMessage(m, LinkKind::kDynamic, b);
  EXPECT_EQ(r.taken, 0u);
  EXPECT_EQ(r.refused, kMaxTransformsPerTfMessage + 1);
  EXPECT_EQ(b.frameCount(), 0);
}

}  // namespace
}  // namespace tessera
