#include "tf/SensorPoseLookup.h"
#include "tests/tf/TfTestSupport.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

using tf_test::kS;
using tf_test::kTol;
using tf_test::Planar;

// map -> odom (1, 2, +90 deg), odom -> base_link (0.5, 0, -30 deg) at 1 s and 1.4 s
// (moving 0.4 m along odom's x in between, within the 0.5 s gap limit), base_link ->
// laser static (0.2, 0.1, 0.3 m up, 180 deg). Looked up at kAt (1.2 s).
constexpr int64_t kAt = 12 * kS / 10;
void BuildMovingRobot(TransformBuffer& b, const Transform3& T_base_laser = Planar(0.2, 0.1, 0.3, M_PI)) {
  ASSERT_TRUE(b.insert({"map", "odom", 1 * kS, Planar(1, 2, 0, M_PI / 2)}, LinkKind::kDynamic).ok());
  ASSERT_TRUE(b.insert({"map", "odom", 14 * kS / 10, Planar(1, 2, 0, M_PI / 2)}, LinkKind::kDynamic).ok());
  ASSERT_TRUE(b.insert({"odom", "base_link", 1 * kS, Planar(0.5, 0, 0, -M_PI / 6)}, LinkKind::kDynamic).ok());
  ASSERT_TRUE(b.insert({"odom", "base_link", 14 * kS / 10, Planar(0.9, 0, 0, -M_PI / 6)}, LinkKind::kDynamic).ok());
  ASSERT_TRUE(b.insert({"base_link", "laser", 0, T_base_laser}, LinkKind::kStatic).ok());
}

TEST(SensorPoseLookupOptions, DefaultsAreValidAndBadValuesAreRefused) {
  EXPECT_TRUE(SensorPoseLookupOptions{}.validate().ok());
  for (double tilt : {-0.1, double{NAN}, double{INFINITY}, M_PI}) {
    SensorPoseLookupOptions o;
    o.max_tilt_rad = tilt;
    EXPECT_FALSE(o.validate().ok()) << tilt;
  }
  SensorPoseLookupOptions o;
  o.world_frame.clear();
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.mount = MountSource::kFixed;
  o.T_vehicle_sensor.x_m = NAN;
  EXPECT_FALSE(o.validate().ok());
}

TEST(SensorPoseLookup, ChainsMapOdomBaseAndTheMountAtTheStamp) {
  TransformBuffer b;
  BuildMovingRobot(b);
  const SensorPoseResult r = LookupSensorPose(b, {}, "laser", kAt);
  ASSERT_EQ(r.outcome, PoseOutcome::kPosed) << r.message;
  // At 1.2 s base_link is at (0.7, 0) in odom, yaw -30 deg; odom (turned 90 deg) puts
  // that at (1 + 0, 2 + 0.7) = (1, 2.7) in map, yaw 90 - 30 = 60 deg.
  EXPECT_NEAR(r.T_world_vehicle.x_m, 1.0, kTol);
  EXPECT_NEAR(r.T_world_vehicle.y_m, 2.7, kTol);
  EXPECT_NEAR(r.T_world_vehicle.yaw_rad, M_PI / 3, kTol);
  // The mount as the plane sees it: the 0.3 m height dropped.
  EXPECT_NEAR(r.T_vehicle_sensor.x_m, 0.2, kTol);
  EXPECT_NEAR(r.T_vehicle_sensor.y_m, 0.1, kTol);
  EXPECT_NEAR(std::abs(r.T_vehicle_sensor.yaw_rad), M_PI, kTol);
  EXPECT_NEAR(r.tilt_rad, 0.0, kTol);
  // Their product is the sensor's own projected pose.
  const Pose2 T_world_sensor = r.T_world_vehicle * r.T_vehicle_sensor;
  const Eigen::Vector2d expected = Eigen::Vector2d(1, 2.7) + Pose2{0, 0, M_PI / 3}.rotation() * Eigen::Vector2d(0.2, 0.1);
  EXPECT_NEAR(T_world_sensor.x_m, expected.x(), kTol);
  EXPECT_NEAR(T_world_sensor.y_m, expected.y(), kTol);
}

TEST(SensorPoseLookup, AFixedMountTakesTheVehiclePoseOnly) {
  TransformBuffer b;
  BuildMovingRobot(b);
  SensorPoseLookupOptions o;
  o.mount = MountSource::kFixed;
  o.T_vehicle_sensor = {0.7, -0.2, 0.25};
  // No frame named: with a fixed mount the sensor frame is not looked up.
  const SensorPoseResult r = LookupSensorPose(b, o, "", kAt);
  ASSERT_EQ(r.outcome, PoseOutcome::kPosed) << r.message;
  EXPECT_NEAR(r.T_world_vehicle.y_m, 2.7, kTol);
  EXPECT_EQ(r.T_vehicle_sensor.x_m, 0.7);
  EXPECT_EQ(r.T_vehicle_sensor.yaw_rad, 0.25);
}

TEST(SensorPoseLookup, ASensorTiltedBeyondTheLimitIsRefusedWithItsAngle) {
  TransformBuffer b;
  // Pitched 3 degrees down: beyond the default 2.
  const Transform3 pitched{Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * M_PI / 180, Eigen::Vector3d::UnitY())), {0, 0, 0.3}};
  BuildMovingRobot(b, pitched);
  const SensorPoseResult r = LookupSensorPose(b, {}, "laser", kAt);
  EXPECT_EQ(r.outcome, PoseOutcome::kTilted);
  EXPECT_NEAR(r.tilt_rad, 3.0 * M_PI / 180, 1e-12);
  EXPECT_NE(r.message.find("3.00 degrees"), std::string::npos) << r.message;
  EXPECT_FALSE(MayResolveLater(r));
  // One degree is within the limit, and posed.
  TransformBuffer level;
  BuildMovingRobot(level, {Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d::UnitY())), {0, 0, 0.3}});
  EXPECT_EQ(LookupSensorPose(level, {}, "laser", kAt).outcome, PoseOutcome::kPosed);
}

TEST(SensorPoseLookup, EachMissingPieceSaysWhyAndWhetherWaitingHelps) {
  TransformBuffer b;
  BuildMovingRobot(b);
  struct Case {
    std::string frame;
    int64_t stamp_ns;
    LookupFailure failure;
    bool may_resolve;
  };
  for (const Case& c : {Case{"camera", kAt, LookupFailure::kUnknownFrame, true},
                        Case{"", kAt, LookupFailure::kUnknownFrame, true},
                        Case{"laser", 3 * kS, LookupFailure::kStampInFuture, true},
                        Case{"laser", kS / 2, LookupFailure::kStampTooOld, false}}) {
    const SensorPoseResult r = LookupSensorPose(b, {}, c.frame, c.stamp_ns);
    EXPECT_EQ(r.outcome, PoseOutcome::kNoTransform) << c.frame;
    EXPECT_EQ(r.failure, c.failure) << c.frame << " " << r.message;
    EXPECT_EQ(MayResolveLater(r), c.may_resolve) << c.frame;
    EXPECT_FALSE(r.message.empty());
  }
  // A history gap: odometry stalled from 1.4 s to 2.5 s; a scan at 2 s is refused for good.
  ASSERT_TRUE(b.insert({"odom", "base_link", 25 * kS / 10, Planar(2, 0, 0, 0)}, LinkKind::kDynamic).ok());
  ASSERT_TRUE(b.insert({"map", "odom", 25 * kS / 10, Planar(1, 2, 0, M_PI / 2)}, LinkKind::kDynamic).ok());
  const SensorPoseResult gap = LookupSensorPose(b, {}, "laser", 2 * kS);
  EXPECT_EQ(gap.failure, LookupFailure::kGap) << gap.message;
  EXPECT_FALSE(MayResolveLater(gap));
  // A tree without the world frame: the robot has no localisation.
  SensorPoseLookupOptions o;
  o.world_frame = "earth";
  const SensorPoseResult r = LookupSensorPose(b, o, "laser", kAt);
  EXPECT_EQ(r.failure, LookupFailure::kUnknownFrame);
  EXPECT_NE(r.message.find("earth"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace tessera

namespace tessera {
namespace {

TEST(SensorPoseLookup, AnOpticalFrameIsTurnedToBodyAxesWhenTheOptionsSaySo) {
  TransformBuffer b;
  BuildMovingRobot(b, Planar(0.2, 0.0, 0.3, 0.25));  // "laser" here: the camera's body, turned 0.25 rad
  // The optical frame as ROS 2 cameras publish it on the body: roll -90, yaw -90 degrees.
  ASSERT_TRUE(b.insert({"laser", "optical", 0, {Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5), {0, 0, 0}}},
                       LinkKind::kStatic)
                  .ok());
  // Taken as body axes, the optical frame leans a right angle: refused.
  const SensorPoseResult as_body = LookupSensorPose(b, {}, "optical", kAt);
  EXPECT_EQ(as_body.outcome, PoseOutcome::kTilted);
  EXPECT_NEAR(as_body.tilt_rad, M_PI / 2, 1e-12);
  SensorPoseLookupOptions o;
  o.sensor_axes = SensorAxes::kOptical;
  const SensorPoseResult r = LookupSensorPose(b, o, "optical", kAt);
  ASSERT_EQ(r.outcome, PoseOutcome::kPosed) << r.message;
  EXPECT_NEAR(r.tilt_rad, 0.0, 1e-12);
  EXPECT_NEAR(r.T_vehicle_sensor.x_m, 0.2, kTol);
  EXPECT_NEAR(r.T_vehicle_sensor.y_m, 0.0, kTol);
  EXPECT_NEAR(r.T_vehicle_sensor.yaw_rad, 0.25, kTol);  // looking where the body looks
}

}  // namespace
}  // namespace tessera
