#include <gtest/gtest.h>

#include <cmath>

#include "tf/PlanarProjection.h"

namespace tessera {
namespace {

constexpr double kDeg = M_PI / 180;

// Roll about x, then pitch about y, then yaw about z (z-y-x Euler, as ROS's RPY).
Eigen::Quaterniond Rpy(double roll_rad, double pitch_rad, double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()));
}

TEST(PlanarProjection, ALevelFrameGivesItsPlanarPoseAndNoTilt) {
  const PlanarProjection p = ProjectToPlane({Rpy(0, 0, 2.5), {1.5, -2.0, 0.7}});
  EXPECT_DOUBLE_EQ(p.pose.x_m, 1.5);
  EXPECT_DOUBLE_EQ(p.pose.y_m, -2.0);
  EXPECT_NEAR(p.pose.yaw_rad, 2.5, 1e-12);
  EXPECT_NEAR(p.tilt_rad, 0.0, 1e-12);
}

TEST(PlanarProjection, YawIsWrappedIntoTheHalfOpenRange) {
  EXPECT_NEAR(ProjectToPlane({Rpy(0, 0, 1.5 * M_PI), {0, 0, 0}}).pose.yaw_rad, -0.5 * M_PI, 1e-12);
}

TEST(PlanarProjection, TiltIsTheAngleOfTheZAxisFromVerticalAndLeavesTheYaw) {
  // cos(tilt) = cos(pitch) cos(roll): the z axis after Ry(pitch) Rx(roll).
  const double roll = 1.5 * kDeg, pitch = -2.0 * kDeg;
  const PlanarProjection p = ProjectToPlane({Rpy(roll, pitch, 0.5), {0, 0, 0}});
  EXPECT_NEAR(p.pose.yaw_rad, 0.5, 1e-12);
  EXPECT_NEAR(p.tilt_rad, std::acos(std::cos(pitch) * std::cos(roll)), 1e-12);
  // A caller's 2 deg limit: 1 deg passes, 2.5 deg does not, whatever the yaw.
  EXPECT_LT(ProjectToPlane({Rpy(1.0 * kDeg, 0, -3.0), {0, 0, 0}}).tilt_rad, 2.0 * kDeg);
  EXPECT_GT(ProjectToPlane({Rpy(0, 2.5 * kDeg, 1.0), {0, 0, 0}}).tilt_rad, 2.0 * kDeg);
}

TEST(PlanarProjection, TiltIsPreciseNearLevel) {
  // acos(R(2, 2)) would give about 1.5e-8 rad of noise here; atan2 gives the angle.
  const PlanarProjection p = ProjectToPlane({Rpy(1e-9, 0, 0), {0, 0, 0}});
  EXPECT_NEAR(p.tilt_rad, 1e-9, 1e-15);
}

TEST(PlanarProjection, AnUpsideDownFrameIsTiltedByPi) {
  EXPECT_NEAR(ProjectToPlane({Rpy(M_PI, 0, 0.3), {0, 0, 0}}).tilt_rad, M_PI, 1e-12);
}

}  // namespace
}  // namespace tessera
