#pragma once
// What the transform tests share: stamps in nanoseconds, their tolerance, planar poses.
#include <cmath>
#include <cstdint>

#include <Eigen/Geometry>

#include "tf/Transform3.h"

namespace tessera::tf_test {

constexpr int64_t kS = 1000000000;  // ns per second
// Hand-computed chains: order-1 values through a few compositions and one quaternion to
// matrix conversion, each a few 1e-16 off; 1e-12 leaves a wide margin and still catches
// a wrong order, sign or frame.
constexpr double kTol = 1e-12;

inline Transform3 Planar(double x_m, double y_m, double z_m, double yaw_rad) {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ())), {x_m, y_m, z_m}};
}

inline double YawOf(const Transform3& T) {
  const Eigen::Matrix3d R = T.rotation.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

}  // namespace tessera::tf_test
