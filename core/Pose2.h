#pragma once
// A rigid transform in the plane. Frames go in names: T_world_sensor maps points
// in the sensor frame to the world frame; T_a_b * T_b_c = T_a_c.
#include <Eigen/Core>
#include <cmath>

namespace tessera {

struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;

  Eigen::Vector2d translation() const { return {x_m, y_m}; }
  Eigen::Matrix2d rotation() const {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    Eigen::Matrix2d r;
    r << c, -s, s, c;
    return r;
  }
  Eigen::Vector2d operator*(const Eigen::Vector2d& p) const { return rotation() * p + translation(); }
  Pose2 operator*(const Pose2& o) const {
    const Eigen::Vector2d t = (*this) * o.translation();
    return {t.x(), t.y(), NormalizeAngle(yaw_rad + o.yaw_rad)};
  }
  Pose2 inverse() const {
    const Eigen::Vector2d t = -(rotation().transpose() * translation());
    return {t.x(), t.y(), NormalizeAngle(-yaw_rad)};
  }
  bool isFinite() const { return std::isfinite(x_m) && std::isfinite(y_m) && std::isfinite(yaw_rad); }

  // Wraps to [-pi, pi).
  static double NormalizeAngle(double a) {
    a = std::fmod(a + M_PI, 2.0 * M_PI);
    if (a < 0) a += 2.0 * M_PI;
    return a - M_PI;
  }
};

}  // namespace tessera
