#include "fusion/SamplingWarp.h"

#include <algorithm>
#include <cmath>

#include "core/FastAtan2.h"
#include "fusion/ModelFootprint.h"

namespace tessera {

Status SamplingWarpOptions::validate() const {
  if (max_samples_per_axis < 1 || max_samples_per_axis > 256)
    return MakeError(ErrorKind::kInvalidArgument, "max_samples_per_axis must be in 1..256");
  return OkStatus();
}

SamplingWarp::SamplingWarp(SamplingWarpOptions options) : options_(options) {}

Status SamplingWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (auto s = options_.validate(); !s) return s;
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  // Work in a frame whose x axis is the middle of the field of view, so one atan2
  // in ]-pi, pi] gives the beam without wrapping (any field of view below a full turn).
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(g.beam_count - 1));
  const Pose2 T_fov_world = (T_world_sensor * Pose2{0.0, 0.0, mid}).inverse();
  const Eigen::Matrix2d R = T_fov_world.rotation();
  const Eigen::Vector2d t = T_fov_world.translation();
  const double dx = out.cell_m;
  const double dtheta = g.beam_count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  const double r_max = InformativeRange(model);
  const double r_max_reach = r_max + dx * M_SQRT2;  // a cell whose centre is beyond cannot overlap
  const double half_ap = 0.5 * g.beam_aperture_rad;
  const double first_rel = g.first_angle_rad - mid;
  const double inv_inc = g.beam_count > 1 ? 1.0 / g.angle_increment_rad : 0.0;
  const double inv_dr = 1.0 / rg.cell_m;
  // Footprints that tile the field of view exactly need no aperture test.
  const bool check_aperture = g.beam_count == 1 || g.beam_aperture_rad < std::abs(g.angle_increment_rad) - 1e-12;
  // eq. 21: m^2 = dx^2 / (rho * drho * dtheta) samples; beyond rho_one a single one.
  const double rho_one = dx * dx / (rg.cell_m * dtheta);

  // Value of the model at a point of the field-of-view frame; 0 outside it.
  auto sample = [&](double fx, double fy) -> float {
    const double rho2 = fx * fx + fy * fy;
    if (rho2 > r_max * r_max) return 0.0f;
    const double rho = std::sqrt(rho2);
    if (rho <= rg.first_range_m) return 0.0f;
    const double theta = FastAtan2(fy, fx);
    // Nearest beam; the casts truncate, which is floor for the non-negative values
    // they accept (llround and ceil were a fifth of the warp's time as libm calls).
    const double bf = g.beam_count == 1 ? 0.5 : (theta - first_rel) * inv_inc + 0.5;
    if (!(bf >= 0.0) || bf >= g.beam_count) return 0.0f;
    const long b = static_cast<long>(bf);
    if (check_aperture && std::abs(theta - (first_rel + b * g.angle_increment_rad)) > half_ap + 1e-12) return 0.0f;
    // Radial cell i covers ]i, i+1] * cell: i = ceil(v) - 1.
    const double v = (rho - rg.first_range_m) * inv_dr;
    int i = static_cast<int>(v);
    if (static_cast<double>(i) == v) --i;
    if (i < 0 || i >= rg.cell_count) return 0.0f;
    return model.beam(static_cast<int>(b))[i];
  };

  const int64_t w = out.width();
  const Eigen::Vector2d step_x = R.col(0) * dx;  // moving one cell east, in the FOV frame
  for (int64_t iy = out.region.min_y; iy < out.region.max_y; ++iy) {
    float* row = out.values.data() + (iy - out.region.min_y) * w;
    Eigen::Vector2d c = R * Eigen::Vector2d((out.region.min_x + 0.5) * dx, (iy + 0.5) * dx) + t;
    for (int64_t ix = out.region.min_x; ix < out.region.max_x; ++ix, c += step_x) {
      float& dst = row[ix - out.region.min_x];
      const double rho2 = c.squaredNorm();
      if (rho2 > r_max_reach * r_max_reach) {
        dst = 0.0f;
        continue;
      }
      if (rho2 >= rho_one * rho_one) {
        dst = sample(c.x(), c.y());
        continue;
      }
      const double rho_c = std::sqrt(rho2);
      const double polar_area = std::max(rho_c, 0.5 * dx) * rg.cell_m * dtheta;
      const int m = std::clamp(static_cast<int>(std::ceil(std::sqrt(dx * dx / polar_area))), 1,
                               options_.max_samples_per_axis);
      double sum = 0.0;
      // The m x m lattice in the world cell, mapped into the FOV frame.
      const Eigen::Vector2d corner = c - 0.5 * R * Eigen::Vector2d(dx, dx);
      const Eigen::Vector2d sx_step = R.col(0) * (dx / m), sy_step = R.col(1) * (dx / m);
      for (int sy = 0; sy < m; ++sy) {
        for (int sx = 0; sx < m; ++sx) {
          const Eigen::Vector2d p = corner + (sx + 0.5) * sx_step + (sy + 0.5) * sy_step;
          sum += sample(p.x(), p.y());
        }
      }
      dst = static_cast<float>(sum / (m * m));
    }
  }
  return OkStatus();
}

}  // namespace tessera
