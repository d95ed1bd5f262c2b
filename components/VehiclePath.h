#pragma once
// A closed, smooth vehicle trajectory for simulation: a rounded rectangle driven
// counter-clockwise at constant speed, so the pose at any time is exact (no
// integration drift) and the loop is periodic. Header-only (the components source
// list is fixed).
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <string>

#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

struct RoundedRectanglePathOptions {
  // The loop's extreme coordinates in the world frame (the path touches each side).
  double x_min_m = 5.0;
  double y_min_m = 7.5;
  double x_max_m = 35.0;
  double y_max_m = 22.5;
  double corner_radius_m = 4.0;  // > 0 so the heading is continuous
  double speed_mps = 2.0;

  Status validate() const {
    const auto bad = [](const std::string& m) { return MakeError(ErrorKind::kInvalidArgument, m); };
    if (!std::isfinite(x_min_m) || !std::isfinite(y_min_m) || !std::isfinite(x_max_m) || !std::isfinite(y_max_m))
      return bad("RoundedRectanglePathOptions: x_min_m, y_min_m, x_max_m, y_max_m must be finite");
    if (!(x_max_m > x_min_m) || !(y_max_m > y_min_m))
      return bad("RoundedRectanglePathOptions: need x_max_m > x_min_m and y_max_m > y_min_m");
    if (!std::isfinite(corner_radius_m) || !(corner_radius_m > 0.0))
      return bad("RoundedRectanglePathOptions: corner_radius_m must be finite and > 0");
    if (2.0 * corner_radius_m > x_max_m - x_min_m || 2.0 * corner_radius_m > y_max_m - y_min_m)
      return bad("RoundedRectanglePathOptions: corner_radius_m must be at most half the smaller side");
    if (!std::isfinite(speed_mps) || !(speed_mps > 0.0))
      return bad("RoundedRectanglePathOptions: speed_mps must be finite and > 0");
    return OkStatus();
  }
};

class VehiclePath {
 public:
  static Expected<VehiclePath> RoundedRectangle(const RoundedRectanglePathOptions& options) {
    if (Status s = options.validate(); !s) return s.error();
    return VehiclePath(options);
  }

  // The aisle loop of SimWorld::ParkingLot(): x in [5, 35] m, y in [7.5, 22.5] m,
  // corners of radius 4 m, 2 m/s; length 58 + 8 pi ~ 83.1 m, period ~ 41.6 s.
  // Starts at (9, 7.5) heading east (+x).
  static VehiclePath DefaultLoop() { return VehiclePath(RoundedRectanglePathOptions{}); }

  // Vehicle pose at time t_s (any real t; periodic with period_s()). The heading is
  // the path's tangent in the direction of travel.
  Pose2 at(double t_s) const {
    double s = std::fmod(t_s * o_.speed_mps, length_m_);
    if (s < 0.0) s += length_m_;
    const double r = o_.corner_radius_m;
    const double half_pi = std::numbers::pi / 2.0;
    // Eight pieces counter-clockwise from the start of the south straight: straight,
    // arc, straight, arc... Each arc turns a quarter at radius r around a corner centre.
    const Eigen::Vector2d centres[4] = {{o_.x_max_m - r, o_.y_min_m + r},
                                        {o_.x_max_m - r, o_.y_max_m - r},
                                        {o_.x_min_m + r, o_.y_max_m - r},
                                        {o_.x_min_m + r, o_.y_min_m + r}};
    const double straights[4] = {straight_x_m_, straight_y_m_, straight_x_m_, straight_y_m_};
    const double arc_m = half_pi * r;
    for (int side = 0; side < 4; ++side) {
      const double heading = side * half_pi;  // east, north, west, south
      const Eigen::Vector2d dir(std::cos(heading), std::sin(heading));
      // Each straight ends where the next arc starts: at the next corner's centre
      // offset outward (to the right of travel) by r.
      const Eigen::Vector2d outward(dir.y(), -dir.x());
      const Eigen::Vector2d straight_end = centres[side] + r * outward;
      if (s <= straights[side]) {
        const Eigen::Vector2d p = straight_end - (straights[side] - s) * dir;
        return {p.x(), p.y(), Pose2::NormalizeAngle(heading)};
      }
      s -= straights[side];
      if (s <= arc_m || side == 3) {
        const double phi = heading - half_pi + s / r;  // polar angle around the centre
        const Eigen::Vector2d p = centres[side] + r * Eigen::Vector2d(std::cos(phi), std::sin(phi));
        return {p.x(), p.y(), Pose2::NormalizeAngle(phi + half_pi)};
      }
      s -= arc_m;
    }
    return {};  // unreachable: the last arc takes the rest
  }

  double period_s() const { return length_m_ / o_.speed_mps; }
  double length_m() const { return length_m_; }
  double speed_mps() const { return o_.speed_mps; }
  const RoundedRectanglePathOptions& options() const { return o_; }

 private:
  explicit VehiclePath(const RoundedRectanglePathOptions& o)
      : o_(o),
        straight_x_m_(o.x_max_m - o.x_min_m - 2.0 * o.corner_radius_m),
        straight_y_m_(o.y_max_m - o.y_min_m - 2.0 * o.corner_radius_m),
        length_m_(2.0 * (straight_x_m_ + straight_y_m_) + 2.0 * std::numbers::pi * o.corner_radius_m) {}

  RoundedRectanglePathOptions o_;
  double straight_x_m_;
  double straight_y_m_;
  double length_m_;
};

}  // namespace tessera
