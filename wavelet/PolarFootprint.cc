#include "wavelet/PolarFootprint.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace tessera {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Geometric margins of PolarFootprint::classify: a box is only given a class when its
// points are farther than this from every boundary of that class, so that the rounding
// of valueAt (atan2, sqrt, the radial division) cannot put a point on the other side.
constexpr double kRadialMarginM = 1e-7;
constexpr double kAngularMarginRad = 1e-9;

inline double WrapPi(double a) {  // to [-pi, pi)
  a = std::fmod(a + M_PI, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - M_PI;
}
inline double WrapInto(double a, double lo) {  // to [lo, lo + 2 pi)
  double r = std::fmod(a - lo, kTwoPi);
  if (r < 0) r += kTwoPi;
  if (r >= kTwoPi) r -= kTwoPi;
  return lo + r;
}

}  // namespace

Expected<PolarFootprint> PolarFootprint::Create(const PolarModel& model, const Pose2& T_world_sensor) {
  if (auto s = model.beams().validate(); !s) return s.error();
  if (auto s = model.radial().validate(); !s) return s.error();
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  PolarFootprint f;
  f.model_ = &model;
  f.x_m_ = T_world_sensor.x_m;
  f.y_m_ = T_world_sensor.y_m;
  f.cos_ = std::cos(T_world_sensor.yaw_rad);
  f.sin_ = std::sin(T_world_sensor.yaw_rad);
  const BeamGeometry& g = model.beams();
  const int n = g.beam_count;
  // Beams are kept counter-clockwise so that one code path serves both orders.
  const bool reversed = n > 1 && g.angle_increment_rad < 0.0;
  f.increment_rad_ = n > 1 ? std::abs(g.angle_increment_rad) : 0.0;
  f.first_angle_rad_ = reversed ? g.first_angle_rad + (n - 1) * g.angle_increment_rad : g.first_angle_rad;
  f.half_aperture_rad_ = 0.5 * g.beam_aperture_rad;
  // Bearings relative to beam 0 are normalised into a window centred on the field of
  // view, so that clamped rounding picks the nearest beam even across the wrap.
  f.window_lo_rad_ = 0.5 * (n - 1) * f.increment_rad_ - M_PI;
  f.first_range_m_ = model.radial().first_range_m;
  f.radial_cell_m_ = model.radial().cell_m;
  f.beams_.resize(static_cast<size_t>(n));
  for (int b = 0; b < n; ++b) {
    Beam& beam = f.beams_[static_cast<size_t>(b)];
    beam.model_beam = reversed ? n - 1 - b : b;
    const float* v = model.beam(beam.model_beam);
    const int m = model.extent(beam.model_beam);
    for (int i = 0; i < m; ++i)
      if (!std::isfinite(v[i]))
        return MakeError(ErrorKind::kInvalidArgument, "model beam " + std::to_string(beam.model_beam) + " cell " +
                                                          std::to_string(i) + " is not finite");
    int k = m > 0 ? 1 : 0;
    while (k < m && v[k] == v[0]) ++k;
    beam.run_value = m > 0 ? v[0] : 0.0f;
    beam.run_end_m = f.first_range_m_ + k * f.radial_cell_m_;
    beam.extent_end_m = f.first_range_m_ + m * f.radial_cell_m_;
    f.max_extent_end_m_ = std::max(f.max_extent_end_m_, m > 0 ? beam.extent_end_m : 0.0);
  }
  return f;
}

double PolarFootprint::relativeAngle(double x_m, double y_m) const {
  const double dx = x_m - x_m_, dy = y_m - y_m_;
  const double xs = cos_ * dx + sin_ * dy, ys = -sin_ * dx + cos_ * dy;
  return WrapInto(std::atan2(ys, xs) - first_angle_rad_, window_lo_rad_);
}

int PolarFootprint::beamOf(double delta_rad) const {
  const int n = static_cast<int>(beams_.size());
  if (n == 1) return 0;
  const long b = std::lround(delta_rad / increment_rad_);
  return static_cast<int>(std::clamp<long>(b, 0, n - 1));
}

float PolarFootprint::valueAt(double x_m, double y_m) const {
  const double dx = x_m - x_m_, dy = y_m - y_m_;
  const double xs = cos_ * dx + sin_ * dy, ys = -sin_ * dx + cos_ * dy;
  const double rho = std::sqrt(xs * xs + ys * ys);
  // Beyond every beam's extent by a whole radial cell: 0 whatever the rounding.
  if (rho > max_extent_end_m_ + radial_cell_m_) return 0.0f;
  const double t = (rho - first_range_m_) / radial_cell_m_;
  if (!(t > 0.0)) return 0.0f;  // cell i = ceil(t) - 1 < 0: inside the first range
  const double delta = WrapInto(std::atan2(ys, xs) - first_angle_rad_, window_lo_rad_);
  const int b = beamOf(delta);
  if (!(std::abs(delta - b * increment_rad_) <= half_aperture_rad_)) return 0.0f;
  const double i = std::ceil(t) - 1.0;
  if (i >= model_->radial().cell_count) return 0.0f;
  return model_->at(beams_[static_cast<size_t>(b)].model_beam, static_cast<int>(i));
}

bool PolarFootprint::covered(double lo_rad, double hi_rad) const {
  const int n = static_cast<int>(beams_.size());
  if (n == 1 || half_aperture_rad_ * 2.0 >= increment_rad_) {
    // Adjacent beams touch or overlap: the covered bearings are one interval.
    return lo_rad >= -half_aperture_rad_ && hi_rad <= (n - 1) * increment_rad_ + half_aperture_rad_;
  }
  // Gaps between beams: covered only within a single beam.
  const int b = beamOf(lo_rad);
  return beamOf(hi_rad) == b && lo_rad >= b * increment_rad_ - half_aperture_rad_ &&
         hi_rad <= b * increment_rad_ + half_aperture_rad_;
}

BlockClassification PolarFootprint::classify(double x0, double y0, double x1, double y1) const {
  BlockClassification zero{BlockKind::kZero, 0.0f, 0.0f};
  if (max_extent_end_m_ <= 0.0) return zero;
  const double cx = std::clamp(x_m_, x0, x1), cy = std::clamp(y_m_, y0, y1);
  const double rho_min = std::hypot(cx - x_m_, cy - y_m_);
  double rho_max = 0.0;
  for (double x : {x0, x1})
    for (double y : {y0, y1}) rho_max = std::max(rho_max, std::hypot(x - x_m_, y - y_m_));
  const double eps_r = kRadialMarginM + 1e-12 * rho_max;
  if (rho_min - eps_r > max_extent_end_m_ || rho_max + eps_r <= first_range_m_) return zero;

  // Bearing intervals (relative to beam 0, in the window) that the box spans.
  struct Piece {
    double lo, hi;
  };
  Piece pieces[2];
  int piece_count = 0;
  bool has_zero = false;  // some point of the box certainly or possibly gets 0
  const double wlo = window_lo_rad_, whi = window_lo_rad_ + kTwoPi;
  if (rho_min <= 1e-9) {
    // The box holds the sensor: every bearing, and points inside the first range.
    pieces[piece_count++] = {wlo, whi};
    has_zero = true;
  } else {
    const double mid = relativeAngle(0.5 * (x0 + x1), 0.5 * (y0 + y1));
    double dmin = 0.0, dmax = 0.0;
    for (double x : {x0, x1})
      for (double y : {y0, y1}) {
        const double d = WrapPi(relativeAngle(x, y) - mid);
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
      }
    const double lo = WrapInto(mid + dmin - kAngularMarginRad, wlo);
    const double hi = lo + (dmax - dmin) + 2.0 * kAngularMarginRad;
    pieces[piece_count++] = {lo, std::min(hi, whi)};
    if (hi >= whi) pieces[piece_count++] = {wlo, hi - kTwoPi};
  }
  const int n = static_cast<int>(beams_.size());
  float lo_v = 0.0f, hi_v = 0.0f;
  bool any_value = false;
  auto add_value = [&](float v) {
    if (!any_value) {
      lo_v = hi_v = v;
      any_value = true;
    } else {
      lo_v = std::min(lo_v, v);
      hi_v = std::max(hi_v, v);
    }
  };
  for (int p = 0; p < piece_count; ++p) {
    const Piece& pc = pieces[p];
    if (!covered(pc.lo, pc.hi)) has_zero = true;
    int b_lo = 0, b_hi = 0;
    if (n > 1) {
      b_lo = static_cast<int>(std::clamp(std::ceil(pc.lo / increment_rad_ - 0.5), 0.0, n - 1.0));
      b_hi = static_cast<int>(std::clamp(std::floor(pc.hi / increment_rad_ + 0.5), 0.0, n - 1.0));
    }
    for (int b = b_lo; b <= b_hi; ++b) {
      const Beam& beam = beams_[static_cast<size_t>(b)];
      if (beam.extent_end_m <= first_range_m_ || rho_min - eps_r > beam.extent_end_m) {
        has_zero = true;  // this beam's part of the box is beyond its extent (or it is empty)
        continue;
      }
      const bool beyond_first = rho_min - eps_r > first_range_m_;
      if (!beyond_first) has_zero = true;
      if (rho_max + eps_r <= beam.run_end_m) {
        add_value(beam.run_value);  // within the leading run (and maybe the first range)
      } else if (beam.run_end_m >= beam.extent_end_m) {
        add_value(beam.run_value);  // no hit zone: run, then 0
        has_zero = true;
      } else {
        return {BlockKind::kMixed, 0.0f, 0.0f};  // meets the hit zone
      }
    }
  }
  if (!any_value) return zero;
  if (has_zero) {
    lo_v = std::min(lo_v, 0.0f);
    hi_v = std::max(hi_v, 0.0f);
  }
  if (lo_v == 0.0f && hi_v == 0.0f) return zero;
  if (!has_zero && lo_v == hi_v) return {BlockKind::kUniform, lo_v, hi_v};
  return {BlockKind::kBounded, lo_v, hi_v};
}

CellBounds PolarFootprint::cellBounds(double cell_m) const {
  double xmin = x_m_, xmax = x_m_, ymin = y_m_, ymax = y_m_;
  bool any = false;
  const double yaw = std::atan2(sin_, cos_);
  for (const Beam& beam : beams_) {
    if (beam.extent_end_m <= first_range_m_) continue;
    any = true;
    const double r = beam.extent_end_m + radial_cell_m_;  // one radial cell of margin
    const int b = static_cast<int>(&beam - beams_.data());
    const double centre = yaw + first_angle_rad_ + b * increment_rad_;
    auto add = [&](double a) {
      const double x = x_m_ + r * std::cos(a), y = y_m_ + r * std::sin(a);
      xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    };
    add(centre - half_aperture_rad_);
    add(centre + half_aperture_rad_);
    // The arc's extremes along x and y where an axis direction lies inside the wedge.
    for (int k = 0; k < 4; ++k) {
      const double axis = k * 0.5 * M_PI;
      if (std::abs(WrapPi(axis - centre)) <= half_aperture_rad_) add(axis);
    }
  }
  if (!any) return {};
  // Cells whose centre (i + 0.5) * cell can lie in [min, max], one cell of slack each side.
  constexpr double kLimit = 4.0e18;
  auto lo = [&](double v) { return static_cast<int64_t>(std::clamp(std::floor(v / cell_m - 0.5) - 1.0, -kLimit, kLimit)); };
  auto hi = [&](double v) { return static_cast<int64_t>(std::clamp(std::floor(v / cell_m - 0.5) + 2.0, -kLimit, kLimit)); };
  return {lo(xmin), lo(ymin), hi(xmax), hi(ymax)};
}

}  // namespace tessera
