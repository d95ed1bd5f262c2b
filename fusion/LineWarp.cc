#include "fusion/LineWarp.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tessera {

Status LineWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (static_cast<int64_t>(out.values.size()) != out.width() * out.height() || out.region.empty())
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  if (!(out.cell_m > 0.0)) return MakeError(ErrorKind::kInvalidArgument, "patch cell_m must be > 0");
  if (auto s = model.beams().validate(); !s) return s.error();
  if (auto s = model.radial().validate(); !s) return s.error();
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "non-finite T_world_sensor");
  std::fill(out.values.begin(), out.values.end(), 0.0f);

  const double c = out.cell_m;
  const int64_t w = out.width(), h = out.height();
  const RadialGeometry& rg = model.radial();
  // Patch-local coordinates: the patch is [0, w·c] x [0, h·c], grid lines at k·c.
  const double px = T_world_sensor.x_m - static_cast<double>(out.region.min_x) * c;
  const double py = T_world_sensor.y_m - static_cast<double>(out.region.min_y) * c;
  const double box_x = static_cast<double>(w) * c, box_y = static_cast<double>(h) * c;
  constexpr double kInf = std::numeric_limits<double>::infinity();

  for (int b = 0; b < model.beams().beam_count; ++b) {
    const int extent = model.extent(b);
    if (extent == 0) continue;
    const float* f = model.beam(b);
    const double a = T_world_sensor.yaw_rad + model.beams().angleOf(b);
    const double dx = std::cos(a), dy = std::sin(a);
    double t_lo = rg.first_range_m, t_hi = rg.first_range_m + extent * rg.cell_m;
    // Slab clipping against the patch.
    auto clip = [&](double p, double d, double box) {
      if (d == 0.0) {
        if (p < 0.0 || p > box) t_hi = -kInf;
        return;
      }
      double t0 = (0.0 - p) / d, t1 = (box - p) / d;
      if (t0 > t1) std::swap(t0, t1);
      t_lo = std::max(t_lo, t0), t_hi = std::min(t_hi, t1);
    };
    clip(px, dx, box_x);
    clip(py, dy, box_y);
    if (!(t_hi > t_lo)) continue;

    // The start cell; on a grid line, the cell the ray moves into.
    const double sx = px + t_lo * dx, sy = py + t_lo * dy;
    int64_t ix = static_cast<int64_t>(std::floor(sx / c)), iy = static_cast<int64_t>(std::floor(sy / c));
    if (dx < 0.0 && static_cast<double>(ix) * c == sx) --ix;
    if (dy < 0.0 && static_cast<double>(iy) * c == sy) --iy;
    const int step_x = dx > 0.0 ? 1 : -1, step_y = dy > 0.0 ? 1 : -1;
    auto next_crossing = [&](int64_t i, double p, double d, int step) {
      if (d == 0.0) return kInf;
      return (static_cast<double>(step > 0 ? i + 1 : i) * c - p) / d;
    };
    double t_max_x = next_crossing(ix, px, dx, step_x), t_max_y = next_crossing(iy, py, dy, step_y);
    const double t_delta_x = dx == 0.0 ? kInf : c / std::abs(dx), t_delta_y = dy == 0.0 ? kInf : c / std::abs(dy);

    double t_in = t_lo;
    while (t_in < t_hi) {
      const double t_out = std::min({t_max_x, t_max_y, t_hi});
      if (t_out > t_in && ix >= 0 && ix < w && iy >= 0 && iy < h) {
        // Radial cell i covers ]first + i·dr, first + (i+1)·dr]: i = ceil(v) - 1.
        const double v = (0.5 * (t_in + t_out) - rg.first_range_m) / rg.cell_m;
        const int i = std::clamp(static_cast<int>(std::ceil(v)) - 1, 0, extent - 1);
        out.values[static_cast<size_t>(iy * w + ix)] += f[i];
      }
      if (t_out >= t_hi) break;
      if (t_max_x < t_max_y) {
        ix += step_x;
        t_max_x += t_delta_x;
      } else {
        iy += step_y;
        t_max_y += t_delta_y;
      }
      t_in = t_out;
    }
  }
  return OkStatus();
}

}  // namespace tessera
