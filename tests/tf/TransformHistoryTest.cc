#include <gtest/gtest.h>

#include <cmath>

#include "tf/TransformHistory.h"
#include "tests/tf/TfTestSupport.h"

namespace tessera {
namespace {

using tf_test::kS;
using tf_test::kTol;
using tf_test::YawOf;

Transform3 Planar(double x_m, double y_m, double yaw_rad) {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ())), {x_m, y_m, 0}};
}

TransformHistory Dynamic(double history_s = 10.0, double max_gap_s = 0.5) {
  TransformHistoryOptions o;
  o.history_s = history_s;
  o.max_gap_s = max_gap_s;
  return TransformHistory(LinkKind::kDynamic, o);
}

TEST(TransformHistoryOptions, DefaultsAreValidAndBadValuesAreRefused) {
  EXPECT_TRUE(TransformHistoryOptions{}.validate().ok());
  EXPECT_EQ(TransformHistoryOptions{}.history_s, 10.0);
  for (const double bad : std::initializer_list<double>{0.0, -1.0, NAN, INFINITY, 1e6}) {
    TransformHistoryOptions o;
    o.history_s = bad;
    EXPECT_FALSE(o.validate().ok()) << bad;
  }
  for (const double bad : std::initializer_list<double>{0.0, -0.1, NAN, 11.0}) {
    TransformHistoryOptions o;
    o.max_gap_s = bad;
    ASSERT_FALSE(o.validate().ok()) << bad;
    EXPECT_NE(o.validate().error().message.find("max_gap_s"), std::string::npos);
  }
}

TEST(TransformHistory, InterpolatesHalfwayBetweenNeighbours) {
  auto h = Dynamic();
  ASSERT_TRUE(h.insert({1 * kS, Planar(0, 2, 0.2)}).ok());
  ASSERT_TRUE(h.insert({1 * kS + kS / 5, Planar(1, 4, 0.8)}).ok());
  auto mid = h.lookup(1 * kS + kS / 10);
  ASSERT_TRUE(mid.ok()) << mid.error().ToString();
  EXPECT_NEAR(mid->translation_m.x(), 0.5, kTol);
  EXPECT_NEAR(mid->translation_m.y(), 3.0, kTol);
  EXPECT_NEAR(YawOf(*mid), 0.5, kTol);
}

TEST(TransformHistory, AStampOnASampleReturnsIt) {
  auto h = Dynamic();
  ASSERT_TRUE(h.insert({0, Planar(1, 0, 0)}).ok());
  ASSERT_TRUE(h.insert({kS / 10, Planar(2, 0, 0)}).ok());
  EXPECT_EQ(h.lookup(0)->translation_m.x(), 1.0);
  EXPECT_EQ(h.lookup(kS / 10)->translation_m.x(), 2.0);
}

TEST(TransformHistory, RefusesToExtrapolateAndSaysWhy) {
  auto h = Dynamic();
  ASSERT_TRUE(h.insert({5 * kS, Planar(0, 0, 0)}).ok());
  ASSERT_TRUE(h.insert({5 * kS + kS / 10, Planar(1, 0, 0)}).ok());
  LookupFailure why{};
  auto old = h.lookup(4 * kS, &why);
  ASSERT_FALSE(old.ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
  EXPECT_EQ(old.error().kind, ErrorKind::kOutOfRange);
  EXPECT_NE(old.error().message.find("stamp too old"), std::string::npos) << old.error().message;
  auto future = h.lookup(5 * kS + kS / 10 + 1, &why);
  ASSERT_FALSE(future.ok());
  EXPECT_EQ(why, LookupFailure::kStampInFuture);
  EXPECT_NE(future.error().message.find("stamp in the future"), std::string::npos) << future.error().message;
  // Stamps no ROS time holds fail the same way, without overflowing.
  EXPECT_FALSE(h.lookup(INT64_MAX, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampInFuture);
  EXPECT_FALSE(h.lookup(INT64_MIN, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
}

TEST(TransformHistory, AGapWiderThanMaxGapIsRefusedNotInterpolated) {
  auto h = Dynamic(10.0, 0.5);
  ASSERT_TRUE(h.insert({0, Planar(0, 0, 0)}).ok());
  ASSERT_TRUE(h.insert({kS / 2, Planar(1, 0, 0)}).ok());  // exactly max_gap_s: interpolates
  ASSERT_TRUE(h.insert({2 * kS, Planar(2, 0, 0)}).ok());  // 1.5 s later: a gap
  EXPECT_TRUE(h.lookup(kS / 4).ok());
  LookupFailure why{};
  auto in_gap = h.lookup(kS, &why);
  ASSERT_FALSE(in_gap.ok());
  EXPECT_EQ(why, LookupFailure::kGap);
  EXPECT_NE(in_gap.error().message.find("gap"), std::string::npos) << in_gap.error().message;
  // The samples at the gap's ends still answer.
  EXPECT_EQ(h.lookup(2 * kS)->translation_m.x(), 2.0);
  EXPECT_EQ(h.lookup(kS / 2)->translation_m.x(), 1.0);
}

TEST(TransformHistory, TheRetentionWindowDropsOldSamplesAndRefusesOlderOnes) {
  auto h = Dynamic(10.0, 2.0);
  for (int s = 0; s <= 12; ++s) ASSERT_TRUE(h.insert({s * kS, Planar(s, 0, 0)}).ok());
  EXPECT_EQ(h.size(), 11u);  // 2 s .. 12 s
  EXPECT_EQ(h.oldestStampNs(), 2 * kS);
  LookupFailure why{};
  EXPECT_FALSE(h.lookup(1 * kS, &why).ok());
  EXPECT_EQ(why, LookupFailure::kStampTooOld);
  auto late = h.insert({1 * kS, Planar(1, 0, 0)});
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(h.size(), 11u);
  // A sample far ahead leaves only itself.
  ASSERT_TRUE(h.insert({100 * kS, Planar(100, 0, 0)}).ok());
  EXPECT_EQ(h.size(), 1u);
}

TEST(TransformHistory, OutOfOrderInsertsAreKeptInStampOrder) {
  auto h = Dynamic();
  for (const int tenth : {3, 1, 4, 0, 2}) ASSERT_TRUE(h.insert({tenth * kS / 10, Planar(tenth, 0, 0)}).ok());
  EXPECT_EQ(h.size(), 5u);
  EXPECT_EQ(h.oldestStampNs(), 0);
  EXPECT_EQ(h.newestStampNs(), 4 * kS / 10);
  for (int twentieth = 0; twentieth <= 8; ++twentieth)
    EXPECT_NEAR(h.lookup(twentieth * kS / 20)->translation_m.x(), 0.5 * twentieth, kTol) << twentieth;
}

TEST(TransformHistory, ASampleAtAStampAlreadyHeldReplacesIt) {
  auto h = Dynamic();
  ASSERT_EQ(*h.insert({kS, Planar(1, 0, 0)}), InsertOutcome::kAdded);
  ASSERT_EQ(*h.insert({kS, Planar(7, 0, 0)}), InsertOutcome::kReplacedSameStamp);
  EXPECT_EQ(h.size(), 1u);
  EXPECT_EQ(h.lookup(kS)->translation_m.x(), 7.0);
}

TEST(TransformHistory, ASingleSampleAnswersOnlyAtItsStamp) {
  auto h = Dynamic();
  ASSERT_TRUE(h.insert({kS, Planar(1, 0, 0)}).ok());
  EXPECT_TRUE(h.lookup(kS).ok());
  EXPECT_FALSE(h.lookup(kS - 1).ok());
  EXPECT_FALSE(h.lookup(kS + 1).ok());
}

TEST(TransformHistory, AStaticLinkIsValidAtEveryStamp) {
  TransformHistory h(LinkKind::kStatic, {});
  ASSERT_TRUE(h.insert({5 * kS, Planar(0.2, 0.1, M_PI)}).ok());
  for (const int64_t t : {int64_t{0}, -kMaxAbsStampNs, kMaxAbsStampNs, 5 * kS, INT64_MIN, INT64_MAX}) {
    auto T = h.lookup(t);
    ASSERT_TRUE(T.ok()) << t;
    EXPECT_EQ(T->translation_m.x(), 0.2);
  }
  // A republished static transform replaces it, whatever its stamp.
  ASSERT_EQ(*h.insert({0, Planar(0.3, 0, 0)}), InsertOutcome::kReplacedSameStamp);
  EXPECT_EQ(h.size(), 1u);
  EXPECT_EQ(h.lookup(99 * kS)->translation_m.x(), 0.3);
}

TEST(TransformHistory, RefusesStampsNoRosTimeHolds) {
  auto h = Dynamic();
  EXPECT_FALSE(h.insert({INT64_MAX, Planar(0, 0, 0)}).ok());
  EXPECT_FALSE(h.insert({-kMaxAbsStampNs - 1, Planar(0, 0, 0)}).ok());
  EXPECT_TRUE(h.empty());
  EXPECT_TRUE(h.insert({kMaxAbsStampNs, Planar(0, 0, 0)}).ok());
}

}  // namespace
}  // namespace tessera
