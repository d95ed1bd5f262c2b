#include <gtest/gtest.h>

#include <cmath>

#include "tf/Transform3.h"
#include "tests/tf/TfTestSupport.h"

namespace tessera {
namespace {

using tf_test::kTol;

Eigen::Quaterniond Yaw(double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
}

double YawOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

TEST(Transform3, ComposeAndInverseAreConsistent) {
  const Transform3 T_a_b{Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                         {1, -2, 0.5}};
  const Transform3 T_b_c{Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0, 1, -1).normalized())),
                         {0.3, 0.4, -2}};
  const Eigen::Vector3d p_c(0.4, -2.0, 1.5);
  const Eigen::Vector3d direct = (T_a_b * T_b_c) * p_c, chained = T_a_b * (T_b_c * p_c);
  EXPECT_LT((direct - chained).norm(), kTol);
  const Transform3 id = T_a_b * T_a_b.inverse();
  EXPECT_LT(id.translation_m.norm(), kTol);
  EXPECT_NEAR(std::abs(id.rotation.w()), 1.0, kTol);
  EXPECT_LT((T_a_b.inverse() * (T_a_b * p_c) - p_c).norm(), kTol);
}

TEST(Transform3, MakeAcceptsAUnitQuaternionAndNormalisesANearlyUnitOne) {
  auto exact = MakeTransform3(Yaw(0.3), {1, 2, 3});
  ASSERT_TRUE(exact.ok());
  EXPECT_NEAR(YawOf(exact->rotation), 0.3, kTol);
  // Four decimals, as a hand-typed static transform has them: squared norm 0.99998.
  auto typed = MakeTransform3(Eigen::Quaterniond(0.7071, 0, 0, 0.7071), {0, 0, 0});
  ASSERT_TRUE(typed.ok()) << typed.error().ToString();
  EXPECT_NEAR(typed->rotation.norm(), 1.0, 1e-15);
  EXPECT_NEAR(YawOf(typed->rotation), M_PI / 2, kTol);
}

TEST(Transform3, MakeRefusesNonFiniteComponents) {
  for (const double bad : {NAN, INFINITY, -INFINITY}) {
    auto q = MakeTransform3(Eigen::Quaterniond(bad, 0, 0, 0), {0, 0, 0});
    ASSERT_FALSE(q.ok());
    EXPECT_EQ(q.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(q.error().message.find("not finite"), std::string::npos) << q.error().message;
    auto t = MakeTransform3(Eigen::Quaterniond::Identity(), {0, bad, 0});
    ASSERT_FALSE(t.ok());
    EXPECT_NE(t.error().message.find("translation is not finite"), std::string::npos) << t.error().message;
  }
}

TEST(Transform3, MakeRefusesQuaternionsFarFromUnit) {
  // Zero (no rotation at all), a doubled one and one just outside tf2's tolerance.
  for (const Eigen::Quaterniond& q :
       {Eigen::Quaterniond(0, 0, 0, 0), Eigen::Quaterniond(2, 0, 0, 0),
        Eigen::Quaterniond(std::sqrt(1.0 + 1.5 * kUnitQuaternionSquaredNormTolerance), 0, 0, 0)}) {
    auto t = MakeTransform3(q, {0, 0, 0});
    ASSERT_FALSE(t.ok()) << q.coeffs().transpose();
    EXPECT_EQ(t.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(t.error().message.find("not a unit quaternion"), std::string::npos) << t.error().message;
  }
  EXPECT_TRUE(
      MakeTransform3(Eigen::Quaterniond(std::sqrt(1.0 + 0.5 * kUnitQuaternionSquaredNormTolerance), 0, 0, 0), {0, 0, 0})
          .ok());
}

TEST(Transform3, InterpolateHalfwayTakesTheMeanTranslationAndTheMeanYaw) {
  const Transform3 a{Yaw(0.2), {1, 2, 3}}, b{Yaw(0.8), {3, -2, 4}};
  const Transform3 mid = Interpolate(a, b, 0.5);
  EXPECT_LT((mid.translation_m - Eigen::Vector3d(2, 0, 3.5)).norm(), kTol);
  EXPECT_NEAR(YawOf(mid.rotation), 0.5, kTol);
  const Transform3 quarter = Interpolate(a, b, 0.25);
  EXPECT_NEAR(YawOf(quarter.rotation), 0.35, kTol);
  EXPECT_LT((Interpolate(a, b, 0.0).translation_m - a.translation_m).norm(), kTol);
  EXPECT_NEAR(YawOf(Interpolate(a, b, 1.0).rotation), 0.8, kTol);
}

TEST(Transform3, InterpolateTakesTheShorterArc) {
  // 170 deg and -170 deg are 20 deg apart through 180 deg, not 340 deg through 0.
  const Transform3 a{Yaw(170 * M_PI / 180), {0, 0, 0}}, b{Yaw(-170 * M_PI / 180), {0, 0, 0}};
  EXPECT_NEAR(std::abs(YawOf(Interpolate(a, b, 0.5).rotation)), M_PI, kTol);
  // The same rotation given as q and -q: no turn at all.
  const Transform3 c{Yaw(0.4), {0, 0, 0}};
  const Transform3 d{Eigen::Quaterniond(-c.rotation.coeffs()), {0, 0, 0}};
  EXPECT_NEAR(YawOf(Interpolate(c, d, 0.5).rotation), 0.4, kTol);
}

}  // namespace
}  // namespace tessera
