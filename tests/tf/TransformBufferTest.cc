#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "tf/TransformBuffer.h"
#include "tests/tf/TfTestSupport.h"

namespace tessera {
namespace {

using tf_test::kS;
using tf_test::kTol;
using tf_test::Planar;
using tf_test::YawOf;

Status Insert(TransformBuffer& b, const std::string& parent, const std::string& child, int64_t stamp_ns,
              const Transform3& T, LinkKind kind = LinkKind::kDynamic) {
  return b.insert({parent, child, stamp_ns, T}, kind);
}

// map -> odom -> base_link dynamic (the same transform at 1 s and 1.2 s), base_link ->
// laser and base_link -> camera static.
constexpr int64_t kRobotStampNs = 11 * kS / 10;  // between the two samples
void BuildRobot(TransformBuffer& b) {
  for (const int64_t t : {1 * kS, 12 * kS / 10}) {
    ASSERT_TRUE(Insert(b, "map", "odom", t, Planar(1, 2, 0, M_PI / 2)).ok());
    ASSERT_TRUE(Insert(b, "odom", "base_link", t, Planar(0.5, 0, 0, -M_PI / 6)).ok());
  }
  ASSERT_TRUE(Insert(b, "base_link", "laser", 0, Planar(0.2, 0.1, 0.3, M_PI), LinkKind::kStatic).ok());
  ASSERT_TRUE(Insert(b, "base_link", "camera", 0, Planar(0, 0, 1, 0), LinkKind::kStatic).ok());
}

TEST(TransformBufferOptions, DefaultsAreValidAndBadValuesAreRefused) {
  EXPECT_TRUE(TransformBufferOptions{}.validate().ok());
  TransformBufferOptions o;
  o.max_frames = 1;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.history.max_gap_s = NAN;
  EXPECT_FALSE(o.validate().ok());
}

TEST(TransformBuffer, ChainsThreeLinksAsComputedByHand) {
  TransformBuffer b;
  BuildRobot(b);
  // map_base = (1, 2, 90 deg) * (0.5, 0, -30 deg) = (1, 2.5, 60 deg); then the laser at
  // (0.2, 0.1) turned by 60 deg: (0.1 - 0.05 sqrt 3, 0.1 sqrt 3 + 0.05), yaw 240 deg.
  auto T_map_laser = b.lookup("map", "laser", kRobotStampNs);
  ASSERT_TRUE(T_map_laser.ok()) << T_map_laser.error().ToString();
  EXPECT_NEAR(T_map_laser->translation_m.x(), 1.1 - 0.05 * std::sqrt(3.0), kTol);
  EXPECT_NEAR(T_map_laser->translation_m.y(), 2.55 + 0.1 * std::sqrt(3.0), kTol);
  EXPECT_NEAR(T_map_laser->translation_m.z(), 0.3, kTol);
  EXPECT_NEAR(YawOf(*T_map_laser), -2 * M_PI / 3, kTol);
  // The other way round is its inverse.
  auto T_laser_map = b.lookup("laser", "map", kRobotStampNs);
  ASSERT_TRUE(T_laser_map.ok());
  const Transform3 id = *T_laser_map * *T_map_laser;
  EXPECT_LT(id.translation_m.norm(), kTol);
  EXPECT_NEAR(std::abs(id.rotation.w()), 1.0, kTol);
}

TEST(TransformBuffer, ChainsThroughTheCommonAncestor) {
  TransformBuffer b;
  BuildRobot(b);
  // camera and laser meet at base_link: T_camera_laser = T_base_camera^-1 T_base_laser,
  // the camera 1 m above base_link and unturned.
  auto T = b.lookup("camera", "laser", kRobotStampNs);
  ASSERT_TRUE(T.ok()) << T.error().ToString();
  EXPECT_LT((T->translation_m - Eigen::Vector3d(0.2, 0.1, -0.7)).norm(), kTol);
  EXPECT_NEAR(std::abs(YawOf(*T)), M_PI, kTol);
  // From odom, the walk is one-sided.
  auto T_odom_camera = b.lookup("odom", "camera", kRobotStampNs);
  ASSERT_TRUE(T_odom_camera.ok());
  EXPECT_LT((T_odom_camera->translation_m - Eigen::Vector3d(0.5, 0, 1)).norm(), kTol);
  // A frame to itself is the identity, at any stamp.
  auto self = b.lookup("laser", "laser", 99 * kS);
  ASSERT_TRUE(self.ok());
  EXPECT_EQ(self->translation_m, Eigen::Vector3d::Zero());
}

TEST(TransformBuffer, InterpolatesEveryLinkAtTheStamp) {
  TransformBuffer b;
  ASSERT_TRUE(Insert(b, "odom", "base_link", 1 * kS, Planar(0, 0, 0, 0.2)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 1 * kS + kS / 10, Planar(1, 0, 0, 0.8)).ok());
  ASSERT_TRUE(Insert(b, "map", "odom", 1 * kS, Planar(0, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "map", "odom", 1 * kS + kS / 10, Planar(0, 2, 0, 0)).ok());
  auto T = b.lookup("map", "base_link", 1 * kS + kS / 20);
  ASSERT_TRUE(T.ok()) << T.error().ToString();
  EXPECT_NEAR(T->translation_m.x(), 0.5, kTol);
  EXPECT_NEAR(T->translation_m.y(), 1.0, kTol);
  EXPECT_NEAR(YawOf(*T), 0.5, kTol);
}

TEST(TransformBuffer, StaticTransformsAnswerAtAnyStamp) {
  TransformBuffer b;
  BuildRobot(b);
  for (const int64_t t : {-kMaxAbsStampNs, int64_t{0}, 50 * kS, kMaxAbsStampNs}) {
    auto T = b.lookup("base_link", "laser", t);
    ASSERT_TRUE(T.ok()) << t;
    EXPECT_NEAR(T->translation_m.x(), 0.2, kTol);
  }
}

TEST(TransformBuffer, EachFailureSaysWhy) {
  TransformBuffer b;
  BuildRobot(b);
  ASSERT_TRUE(Insert(b, "world", "other_robot", kS, Planar(0, 0, 0, 0)).ok());
  struct Case {
    std::string target, source;
    int64_t stamp_ns;
    LookupFailure reason;
    std::string in_message;
  };
  for (const Case& c :
       {Case{"map", "lidar_2", kS, LookupFailure::kUnknownFrame, "unknown frame: no transform names frame 'lidar_2'"},
        Case{"nowhere", "laser", kS, LookupFailure::kUnknownFrame, "'nowhere'"},
        Case{"world", "laser", kS, LookupFailure::kNoPath, "no path: from 'laser' (tree of 'map') to 'world'"},
        Case{"map", "laser", kS / 2, LookupFailure::kStampTooOld, "stamp too old"},
        Case{"map", "laser", 3 * kS, LookupFailure::kStampInFuture, "stamp in the future"}}) {
    LookupFailure why{};
    auto T = b.lookup(c.target, c.source, c.stamp_ns, &why);
    ASSERT_FALSE(T.ok()) << c.target << " <- " << c.source;
    EXPECT_EQ(why, c.reason) << T.error().message;
    EXPECT_NE(T.error().message.find(c.in_message), std::string::npos) << T.error().message;
    EXPECT_NE(T.error().message.find(ToString(c.reason)), std::string::npos) << T.error().message;
  }
  // A link's failure names the link.
  auto future = b.lookup("map", "laser", 3 * kS);
  EXPECT_NE(future.error().message.find("link 'odom' -> 'base_link'"), std::string::npos) << future.error().message;
}

TEST(TransformBuffer, AScanInAGapIsRefusedNotInterpolated) {
  TransformBuffer b;  // max_gap_s 0.5 by default
  ASSERT_TRUE(Insert(b, "odom", "base_link", 0, Planar(0, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 2 * kS, Planar(2, 0, 0, 0)).ok());
  LookupFailure why{};
  auto T = b.lookup("odom", "base_link", kS, &why);
  ASSERT_FALSE(T.ok());
  EXPECT_EQ(why, LookupFailure::kGap);
  EXPECT_NE(T.error().message.find("gap"), std::string::npos);
}

TEST(TransformBuffer, AFrameThatChangesParentRebuildsTheTree) {
  TransformBuffer b;
  BuildRobot(b);
  ASSERT_EQ(b.parentOf("laser"), "base_link");
  // The laser is now published under the camera.
  ASSERT_TRUE(Insert(b, "camera", "laser", 0, Planar(0, 0, 0.5, 0), LinkKind::kStatic).ok());
  EXPECT_EQ(b.parentOf("laser"), "camera");
  EXPECT_EQ(b.stats().links_rebuilt, 1u);
  auto T = b.lookup("base_link", "laser", kRobotStampNs);
  ASSERT_TRUE(T.ok()) << T.error().ToString();
  EXPECT_LT((T->translation_m - Eigen::Vector3d(0, 0, 1.5)).norm(), kTol);
  // A change of kind (static to dynamic) starts a new history too.
  ASSERT_TRUE(Insert(b, "camera", "laser", 5 * kS, Planar(0, 0, 0.5, 0)).ok());
  EXPECT_EQ(b.stats().links_rebuilt, 2u);
  LookupFailure why{};
  EXPECT_FALSE(b.lookup("camera", "laser", 4 * kS, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
}

TEST(TransformBuffer, FrameLoopsAreRefusedAndCounted) {
  TransformBuffer b;
  BuildRobot(b);
  auto loop = Insert(b, "laser", "map", kS, Planar(0, 0, 0, 0));
  ASSERT_FALSE(loop.ok());
  EXPECT_EQ(loop.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(loop.error().message.find("frame loop"), std::string::npos) << loop.error().message;
  auto self = Insert(b, "odom", "odom", kS, Planar(0, 0, 0, 0));
  ASSERT_FALSE(self.ok());
  EXPECT_NE(self.error().message.find("own parent"), std::string::npos) << self.error().message;
  EXPECT_EQ(b.stats().refused_loop, 2u);
  // The tree is as it was.
  EXPECT_EQ(b.parentOf("map"), std::nullopt);
  EXPECT_EQ(b.parentOf("odom"), "map");
  EXPECT_TRUE(b.lookup("map", "laser", kRobotStampNs).ok());
}

TEST(TransformBuffer, TheRetentionWindowDropsOldSamples) {
  TransformBufferOptions o;
  o.history.history_s = 10.0;
  TransformBuffer b(o);
  ASSERT_TRUE(Insert(b, "odom", "base_link", 0, Planar(0, 0, 0, 0)).ok());
  EXPECT_TRUE(b.lookup("odom", "base_link", 0).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 11 * kS, Planar(0, 0, 0, 0)).ok());
  LookupFailure why{};
  EXPECT_FALSE(b.lookup("odom", "base_link", 0, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
  EXPECT_FALSE(Insert(b, "odom", "base_link", 0, Planar(0, 0, 0, 0)).ok());
  EXPECT_EQ(b.stats().refused_too_old, 1u);
}

TEST(TransformBuffer, DuplicateStampsReplaceAndOutOfOrderInsertsInterpolate) {
  TransformBuffer b;
  ASSERT_TRUE(Insert(b, "odom", "base_link", 2 * kS / 10, Planar(2, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 0, Planar(0, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 1 * kS / 10, Planar(5, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 1 * kS / 10, Planar(1, 0, 0, 0)).ok());
  EXPECT_EQ(b.stats().inserted, 4u);
  EXPECT_EQ(b.stats().replaced_same_stamp, 1u);
  EXPECT_NEAR(b.lookup("odom", "base_link", 15 * kS / 100)->translation_m.x(), 1.5, kTol);
  EXPECT_NEAR(b.lookup("odom", "base_link", 5 * kS / 100)->translation_m.x(), 0.5, kTol);
}

TEST(TransformBuffer, NanAndNonUnitQuaternionsAreRefusedAndCounted) {
  TransformBuffer b;
  const Transform3 nan_rotation{Eigen::Quaterniond(NAN, 0, 0, 1), {0, 0, 0}};
  const Transform3 nan_translation{Eigen::Quaterniond::Identity(), {0, NAN, 0}};
  const Transform3 non_unit{Eigen::Quaterniond(0.5, 0, 0, 0.5), {0, 0, 0}};
  const Transform3 zero{Eigen::Quaterniond(0, 0, 0, 0), {0, 0, 0}};
  for (const Transform3& bad : {nan_rotation, nan_translation, non_unit, zero}) {
    auto s = Insert(b, "odom", "base_link", kS, bad);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(s.error().message.find("'odom' -> 'base_link' refused"), std::string::npos) << s.error().message;
  }
  EXPECT_FALSE(Insert(b, "", "base_link", kS, Planar(0, 0, 0, 0)).ok());
  EXPECT_FALSE(Insert(b, "odom", "base_link", INT64_MAX, Planar(0, 0, 0, 0)).ok());
  EXPECT_EQ(b.stats().refused_invalid, 6u);
  EXPECT_EQ(b.frameCount(), 0);  // nothing refused leaves a frame behind
  // A nearly unit one is taken, normalised.
  ASSERT_TRUE(Insert(b, "odom", "base_link", kS, {Eigen::Quaterniond(0.7071, 0, 0, 0.7071), {0, 0, 0}}).ok());
  EXPECT_NEAR(b.lookup("odom", "base_link", kS)->rotation.norm(), 1.0, 1e-15);
}

TEST(TransformBuffer, RefusesFramesBeyondItsLimit) {
  TransformBufferOptions o;
  o.max_frames = 3;
  TransformBuffer b(o);
  ASSERT_TRUE(Insert(b, "map", "odom", kS, Planar(0, 0, 0, 0)).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", kS, Planar(0, 0, 0, 0)).ok());
  auto s = Insert(b, "base_link", "laser", kS, Planar(0, 0, 0, 0));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(b.stats().refused_frame_limit, 1u);
  EXPECT_EQ(b.frameCount(), 3);
  EXPECT_FALSE(b.hasFrame("laser"));
  // Links between known frames are still taken.
  EXPECT_TRUE(Insert(b, "odom", "base_link", 2 * kS / 10 + kS, Planar(0, 0, 0, 0)).ok());
}

TEST(TransformBuffer, InsertsAndLookupsFromTwoThreads) {
  // The DDS listener inserts while the scan thread looks up (run under TSan in CI).
  TransformBuffer b;
  ASSERT_TRUE(Insert(b, "map", "odom", 0, Planar(0, 0, 0, 0), LinkKind::kStatic).ok());
  ASSERT_TRUE(Insert(b, "odom", "base_link", 0, Planar(0, 0, 0, 0)).ok());
  // 9 s of samples at 100 Hz: the 10 s window keeps stamp 0 throughout, so every
  // lookup at it answers whatever the interleaving.
  constexpr int kSamples = 900;
  std::thread writer([&] {
    for (int i = 1; i <= kSamples; ++i)
      EXPECT_TRUE(Insert(b, "odom", "base_link", i * kS / 100, Planar(i, 0, 0, 0)).ok());
  });
  int answered = 0;
  for (int i = 0; i < kSamples; ++i) answered += b.lookup("map", "base_link", 0).ok() ? 1 : 0;
  writer.join();
  EXPECT_EQ(b.stats().inserted, kSamples + 2u);
  EXPECT_EQ(answered, kSamples);
}

}  // namespace
}  // namespace tessera
