#include "core/Pose2.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

TEST(Pose2, ComposeAndInverseAreConsistent) {
  const Pose2 T_a_b{1.0, 2.0, 0.5}, T_b_c{-0.3, 0.7, -1.2};
  const Pose2 T_a_c = T_a_b * T_b_c;
  const Eigen::Vector2d p_c(0.4, -2.0);
  const Eigen::Vector2d direct = T_a_c * p_c, chained = T_a_b * (T_b_c * p_c);
  EXPECT_NEAR(direct.x(), chained.x(), 1e-12);
  EXPECT_NEAR(direct.y(), chained.y(), 1e-12);
  const Pose2 id = T_a_b * T_a_b.inverse();
  EXPECT_NEAR(id.x_m, 0.0, 1e-12);
  EXPECT_NEAR(id.y_m, 0.0, 1e-12);
  EXPECT_NEAR(id.yaw_rad, 0.0, 1e-12);
}

TEST(Pose2, RotatesCounterClockwise) {
  const Pose2 T{0.0, 0.0, M_PI / 2};
  const Eigen::Vector2d p = T * Eigen::Vector2d(1.0, 0.0);
  EXPECT_NEAR(p.x(), 0.0, 1e-12);
  EXPECT_NEAR(p.y(), 1.0, 1e-12);
}

TEST(Pose2, NormalizeAngleWrapsIntoHalfOpenRange) {
  EXPECT_NEAR(Pose2::NormalizeAngle(3 * M_PI), -M_PI, 1e-12);
  EXPECT_NEAR(Pose2::NormalizeAngle(-M_PI / 2 - 4 * M_PI), -M_PI / 2, 1e-12);
  EXPECT_NEAR(Pose2::NormalizeAngle(0.25), 0.25, 1e-15);
}

TEST(Pose2, DetectsNonFinite) {
  EXPECT_TRUE((Pose2{1, 2, 3}).isFinite());
  EXPECT_FALSE((Pose2{NAN, 2, 3}).isFinite());
  EXPECT_FALSE((Pose2{1, INFINITY, 3}).isFinite());
}

}  // namespace
}  // namespace tessera
