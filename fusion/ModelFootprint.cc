#include "fusion/ModelFootprint.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace tessera {

double InformativeRange(const PolarModel& model) {
  return model.informativeRange();  // cached per beam by the model
}

CellBounds SectorFootprint(const BeamGeometry& g, double r, const Pose2& T_world_sensor, double cell_m) {
  if (!(r > 0.0)) return {};
  // The sector's bounding box: its apex, the two edge rays' ends, and every axis
  // direction (0, 90, 180, 270 degrees) that lies inside the sector.
  const double a0 = g.first_angle_rad - 0.5 * g.beam_aperture_rad * (g.angle_increment_rad >= 0 ? 1 : -1);
  const double a1 = g.angleOf(g.beam_count - 1) + 0.5 * g.beam_aperture_rad * (g.angle_increment_rad >= 0 ? 1 : -1);
  const double lo = std::min(a0, a1), hi = std::max(a0, a1);
  double angles[2 + 17] = {lo, hi};
  int n = 2;
  // World axis directions, expressed in the sensor frame: where the arc reaches
  // furthest in x or y.
  for (int k = -8; k <= 8; ++k) {
    const double a = k * M_PI / 2 - T_world_sensor.yaw_rad;
    if (a > lo && a < hi) angles[n++] = a;
  }
  double min_x = T_world_sensor.x_m, max_x = min_x, min_y = T_world_sensor.y_m, max_y = min_y;
  for (int k = 0; k < n; ++k) {
    const double wa = angles[k] + T_world_sensor.yaw_rad;
    const double x = T_world_sensor.x_m + r * std::cos(wa), y = T_world_sensor.y_m + r * std::sin(wa);
    min_x = std::min(min_x, x), max_x = std::max(max_x, x), min_y = std::min(min_y, y), max_y = std::max(max_y, y);
  }
  // Any finite input (a model from the wire whose first range is 1e300 m) gives cell
  // indices that fit int64 with room for the margins and for max - min: clamped before
  // the conversion, whose overflow is undefined. Such a footprint is too large for
  // every consumer, which refuses it by its size.
  constexpr double kLimit = 0x1p61;
  const auto cell = [&](double v) {
    return static_cast<int64_t>(std::clamp(std::floor(v / cell_m), -kLimit, kLimit));
  };
  return {cell(min_x) - 1, cell(min_y) - 1, cell(max_x) + 2, cell(max_y) + 2};
}

CellBounds ModelFootprint(const PolarModel& model, const Pose2& T_world_sensor, double cell_m) {
  return SectorFootprint(model.beams(), InformativeRange(model), T_world_sensor, cell_m);
}

}  // namespace tessera
