#pragma once
// An analytic world for the tests' synthetic scans: the walls of the room
// [-3, 3] x [-2, 2] m, seen from (x_m, y_m) along yaw_rad.
#include <algorithm>
#include <cmath>
#include <limits>

namespace tessera {

// Range to the first wall, or max_range_m when that is nearer (no return beyond).
inline double RoomRange(double x_m, double y_m, double yaw_rad, double max_range_m) {
  const double dx = std::cos(yaw_rad), dy = std::sin(yaw_rad);
  double t = std::numeric_limits<double>::infinity();
  if (dx > 1e-9) t = std::min(t, (3.0 - x_m) / dx);
  if (dx < -1e-9) t = std::min(t, (-3.0 - x_m) / dx);
  if (dy > 1e-9) t = std::min(t, (2.0 - y_m) / dy);
  if (dy < -1e-9) t = std::min(t, (-2.0 - y_m) / dy);
  return std::min(t, max_range_m);
}

}  // namespace tessera
