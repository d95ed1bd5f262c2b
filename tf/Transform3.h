#pragma once
// A rigid transform in space: a unit quaternion and a translation. Frames go in names:
// T_parent_child maps points in the child frame to the parent frame, and
// T_a_b * T_b_c = T_a_c (the convention of core/Pose2.h, in 3D).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/Expected.h"

namespace tessera {

struct Transform3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation_m; }
  Transform3 operator*(const Transform3& o) const {
    return {rotation * o.rotation, rotation * o.translation_m + translation_m};
  }
  Transform3 inverse() const {
    const Eigen::Quaterniond r = rotation.conjugate();
    return {r, -(r * translation_m)};
  }
};

// How far a quaternion's squared norm may stray from 1 and still be taken (then
// normalised): tf2's own tolerance, so a transform a ROS 2 robot's tf2 accepts is
// accepted here, and one it refuses is refused. Quaternions computed in float, or
// typed with four decimals (0.7071), are well inside it.
inline constexpr double kUnitQuaternionSquaredNormTolerance = 0.01;

// The transform a message carries, checked: every component finite and the quaternion
// unit within kUnitQuaternionSquaredNormTolerance (returned normalised, so that chains
// of compositions stay rotations). Anything else is refused with kInvalidArgument,
// never repaired: a zero or far-from-unit quaternion has no rotation to recover.
Expected<Transform3> MakeTransform3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation_m);

// The transform `fraction` of the way from `a` (0) to `b` (1): linear in translation,
// slerp in rotation (the shorter arc).
Transform3 Interpolate(const Transform3& a, const Transform3& b, double fraction);

}  // namespace tessera
