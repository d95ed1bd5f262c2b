#include "gateway/WaveletMap.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/Check.h"

namespace tessera {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Geometric margins of PolarFootprint::classify: a box is only given a class when its
// points are farther than this from every boundary of that class, so that the rounding
// of valueAt (atan2, sqrt, the radial division) cannot put a point on the other side.
constexpr double kRadialMarginM = 1e-7;
constexpr double kAngularMarginRad = 1e-9;
// Relative to the clamp: a value this close to a clamp bound counts as at the bound
// (Algorithm 2's stop) and clamped updates snap it onto the bound (SnapToClamp).
// Stored coefficients carry float rounding (ulp(7) = 4.8e-7) that grows with depth, so
// an exactly clamped region reads -7 +- a few 1e-6. 2e-6 * 7 = 1.4e-5 covers it: on the
// shared logs the tree then has as many nodes as the dense map has non-uniform blocks
// (+0.01%; with 5e-7, fr-campus at 5 cm kept 1.3% extra finest nodes). It is the most a
// snap or a stop moves a value.
constexpr double kAtClampRelTolerance = 2e-6;

// --- Haar step (unnormalised), in double --------------------------------------------
// Children: 0 = (lower x, lower y), 1 = (upper x, lower y), 2 = (lower x, upper y), 3 = both upper.
inline void Forward(const double c[4], double& s, double d[3]) {
  // Pairwise sums: four equal inputs give exactly that value and exactly zero details.
  const double a = c[0] + c[1], b = c[2] + c[3], e = c[0] - c[1], f = c[2] - c[3];
  s = (a + b) * 0.25;
  d[0] = (e + f) * 0.25;  // dx: lower-x minus upper-x
  d[1] = (a - b) * 0.25;  // dy: lower-y minus upper-y
  d[2] = (e - f) * 0.25;  // dxy
}
inline void Inverse(double s, const float d[3], double c[4]) {
  const double dx = d[0], dy = d[1], dxy = d[2];
  c[0] = s + dx + dy + dxy;
  c[1] = s - dx + dy - dxy;
  c[2] = s + dx - dy - dxy;
  c[3] = s - dx - dy + dxy;
}
inline double ChildOf(double s, const float d[3], int q) {
  const double sx = (q & 1) ? -1.0 : 1.0, sy = (q & 2) ? -1.0 : 1.0;
  return s + sx * d[0] + sy * d[1] + sx * sy * d[2];
}
inline bool IsZero(const float d[3]) { return d[0] == 0.0f && d[1] == 0.0f && d[2] == 0.0f; }
inline int Rank(uint8_t mask, int q) { return std::popcount(static_cast<unsigned>(mask & ((1u << q) - 1u))); }
inline int Popcount(unsigned v) { return std::popcount(v); }
inline uint64_t CellsAt(int level) { return uint64_t{1} << (2 * level); }

using InnerNode = WaveletMap::InnerNode;
using FineNode = WaveletMap::FineNode;

inline bool PrunableFine(const FineNode& f, unsigned nibble) { return IsZero(f.d) && (nibble == 0 || nibble == 0xF); }
inline uint16_t AllObservedBits(int level) { return level == 2 ? 0xFFFF : 0xF; }
inline bool PrunableInner(const InnerNode& n, int level) {
  return n.child_mask == 0 && IsZero(n.d) && (n.observed == 0 || n.observed == AllObservedBits(level));
}
// A node standing for a uniform block (all details 0, no children).
inline InnerNode UniformInner(int level, bool observed) {
  InnerNode n;
  n.observed = observed ? AllObservedBits(level) : 0;
  n.observed_count = (observed && level <= 15) ? static_cast<uint32_t>(CellsAt(level)) : 0;
  return n;
}

// Clamped updates snap a value within `tolerance` of a clamp bound to the bound, on
// every cell they visit, whether or not this update touches it: rounding noise (a few
// ulps) would otherwise keep exactly saturated neighbours apart and nothing would be
// pruned. Costs at most `tolerance` of error.
inline double SnapToClamp(double v, double clamp, double tolerance) {
  if (std::abs(v + clamp) <= tolerance) return -clamp;
  if (std::abs(v - clamp) <= tolerance) return clamp;
  return v;
}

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

// =======================================================================================
// PolarFootprint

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

// =======================================================================================
// Options

Status WaveletMapOptions::validate() const {
  if (!std::isfinite(cell_m) || !(cell_m >= 1e-4) || cell_m > 1e3)
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.0001, 1000] m");
  return OkStatus();
}

Status RasterOptions::validate() const {
  if (!std::isfinite(clamp_log_odds) || !(clamp_log_odds > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  return OkStatus();
}

// =======================================================================================
// Pools

template <class Node>
uint32_t WaveletMap::Pool<Node>::allocate(int size) {
  TESSERA_CHECK(size >= 1 && size <= 4);
  live += static_cast<size_t>(size);
  auto& list = free[static_cast<size_t>(size)];
  if (!list.empty()) {
    const uint32_t first = list.back();
    list.pop_back();
    return first;
  }
  TESSERA_CHECK(slots.size() + static_cast<size_t>(size) < std::numeric_limits<uint32_t>::max());
  const auto first = static_cast<uint32_t>(slots.size());
  slots.resize(slots.size() + static_cast<size_t>(size));
  return first;
}

template <class Node>
void WaveletMap::Pool<Node>::release(uint32_t first, int size) {
  TESSERA_CHECK(size >= 1 && size <= 4 && live >= static_cast<size_t>(size));
  live -= static_cast<size_t>(size);
  free[static_cast<size_t>(size)].push_back(first);
}

template <class Node>
size_t WaveletMap::Pool<Node>::bytes() const {
  size_t b = slots.capacity() * sizeof(Node);
  for (const auto& l : free) b += l.capacity() * sizeof(uint32_t);
  return b;
}

namespace {

// Loads the children of `node` into kids[0..3] (present ones only).
template <class Node, class PoolT>
void LoadGroup(const PoolT& pool, const InnerNode& node, Node kids[4]) {
  int k = 0;
  for (int q = 0; q < 4; ++q)
    if (node.child_mask & (1u << q)) kids[q] = pool.slots[node.children + static_cast<uint32_t>(k++)];
}

// Writes kids back, reallocating the group when the set of present children changed.
template <class Node, class PoolT>
void StoreGroup(PoolT& pool, InnerNode& node, uint8_t new_mask, const Node kids[4]) {
  const uint8_t old_mask = node.child_mask;
  if (old_mask != new_mask) {
    if (old_mask != 0) pool.release(node.children, Popcount(old_mask));
    node.children = new_mask != 0 ? pool.allocate(Popcount(new_mask)) : 0;
    node.child_mask = new_mask;
  }
  int k = 0;
  for (int q = 0; q < 4; ++q)
    if (new_mask & (1u << q)) pool.slots[node.children + static_cast<uint32_t>(k++)] = kids[q];
}

}  // namespace

// =======================================================================================
// The update recursion, shared by patches, single cells and rasterization.

namespace {
// Observed cells below a node of level 3..15 from its children (counts above level 15
// would not fit and are computed on demand).
void RecountInner(InnerNode& node, int level, const InnerNode kids[4]) {
  if (level > 15) return;
  uint64_t c = 0;
  for (int q = 0; q < 4; ++q) {
    if (node.child_mask & (1u << q)) c += kids[q].observed_count;
    else if (node.observed & (1u << q)) c += CellsAt(level - 1);
  }
  node.observed_count = static_cast<uint32_t>(c);
}

struct Action {
  enum Kind { kKeep, kSetUniform, kShift, kRecurse } kind = kKeep;
  double value = 0.0;
  bool observe = true;  // kSetUniform: the block becomes wholly observed (false: a snap)
};

// A uniform block that a clamped update leaves alone is still snapped onto the bound.
inline Action KeepOrSnap(bool uniform, double value, double clamp, double tolerance) {
  if (!uniform) return {};
  const double snapped = SnapToClamp(value, clamp, tolerance);
  return snapped == value ? Action{} : Action{Action::kSetUniform, snapped, false};
}
}  // namespace

template <class P>
struct Updater {
  WaveletMap& m;
  P& policy;
  struct Result {
    double s;
    bool changed;
  };

  void run() {
    const int L = m.root_level_;
    const int64_t o = -(int64_t{1} << (L - 1));
    const Result r = inner(m.root_, L, o, o, m.root_scaling_);
    if (r.changed) m.root_scaling_ = static_cast<float>(r.s);
  }

  // Marks every cell of a present node's block observed (Algorithm 1's uniform shift).
  void markObserved(InnerNode& node, int level) {
    if (level <= 15 && node.observed_count == CellsAt(level)) return;
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q)
        if ((mask & (1u << q)) && IsZero(kids[q].d)) mask &= static_cast<uint8_t>(~(1u << q));
      node.observed = 0xFFFF;
      StoreGroup(m.fine_, node, mask, kids);
      node.observed_count = 16;
      return;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      if (!(mask & (1u << q))) continue;
      markObserved(kids[q], level - 1);
      if (PrunableInner(kids[q], level - 1)) mask &= static_cast<uint8_t>(~(1u << q));
    }
    StoreGroup(m.inner_, node, mask, kids);
    node.observed = static_cast<uint16_t>(~mask & 0xF);
    RecountInner(node, level, kids);
  }

  Result fine(FineNode& node, int64_t bx, int64_t by, double s, unsigned& nibble) {
    double c[4];
    Inverse(s, node.d, c);
    bool changed = false;
    for (int j = 0; j < 4; ++j) {
      double v = c[j];
      if (policy.cell(bx + (j & 1), by + (j >> 1), v)) nibble |= 1u << j;
      if (v != c[j]) {
        c[j] = v;
        changed = true;
      }
    }
    if (!changed) return {s, false};
    double s2, d[3];
    Forward(c, s2, d);
    for (int k = 0; k < 3; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }

  Result inner(InnerNode& node, int level, int64_t bx, int64_t by, double s) {
    double cs[4];
    Inverse(s, node.d, cs);
    const int64_t half = int64_t{1} << (level - 1);
    bool changed = false;
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q) {
        const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
        bool present = mask & (1u << q);
        unsigned nibble = (node.observed >> (4 * q)) & 0xFu;
        const Action a = policy.classify(1, cbx, cby, !present, cs[q]);
        switch (a.kind) {
          case Action::kKeep: break;
          case Action::kSetUniform:
            TESSERA_CHECK(!present);
            if (a.value != cs[q]) changed = true;
            cs[q] = a.value;
            if (a.observe) nibble = 0xF;
            break;
          case Action::kShift:
            cs[q] += a.value;
            changed = true;
            nibble = 0xF;
            break;
          case Action::kRecurse: {
            if (!present) {
              kids[q] = FineNode{};
              present = true;
            }
            const Result r = fine(kids[q], cbx, cby, cs[q], nibble);
            if (r.changed) {
              cs[q] = r.s;
              changed = true;
            }
            break;
          }
        }
        if (present && PrunableFine(kids[q], nibble)) present = false;
        mask = present ? (mask | (1u << q)) : (mask & ~(1u << q));
        node.observed = static_cast<uint16_t>((node.observed & ~(0xFu << (4 * q))) | (nibble << (4 * q)));
      }
      StoreGroup(m.fine_, node, mask, kids);
      node.observed_count = static_cast<uint32_t>(Popcount(node.observed));
    } else {
      const int cl = level - 1;
      InnerNode kids[4];
      LoadGroup(m.inner_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q) {
        const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
        bool present = mask & (1u << q);
        bool full = !present && (node.observed & (1u << q));
        const Action a = policy.classify(cl, cbx, cby, !present, cs[q]);
        switch (a.kind) {
          case Action::kKeep: break;
          case Action::kSetUniform:
            TESSERA_CHECK(!present);
            if (a.value != cs[q]) changed = true;
            cs[q] = a.value;
            if (a.observe) full = true;
            break;
          case Action::kShift:
            cs[q] += a.value;
            changed = true;
            if (present) markObserved(kids[q], cl);
            else full = true;
            break;
          case Action::kRecurse: {
            if (!present) {
              kids[q] = UniformInner(cl, full);
              present = true;
            }
            const Result r = inner(kids[q], cl, cbx, cby, cs[q]);
            if (r.changed) {
              cs[q] = r.s;
              changed = true;
            }
            break;
          }
        }
        if (present && PrunableInner(kids[q], cl)) {
          present = false;
          full = kids[q].observed != 0;
        }
        if (present) full = false;
        mask = present ? (mask | (1u << q)) : (mask & ~(1u << q));
        node.observed = static_cast<uint16_t>(full ? (node.observed | (1u << q)) : (node.observed & ~(1u << q)));
      }
      StoreGroup(m.inner_, node, mask, kids);
      RecountInner(node, level, kids);
    }
    if (!changed) return {s, false};
    double s2, d[3];
    Forward(cs, s2, d);
    for (int k = 0; k < 3; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }
};

namespace {

// A dense patch: linear (add) or clamped (fuse). A summed-area table of "delta != 0"
// lets blocks with nothing to add be skipped in O(1).
struct PatchPolicy {
  CellBounds bounds;
  const float* values;
  int64_t width;
  bool clamped;
  double clamp;
  std::vector<uint32_t> sat;  // (width + 1) x (height + 1)

  PatchPolicy(const CellBounds& b, const float* v, bool c, double limit)
      : bounds(b), values(v), width(b.max_x - b.min_x), clamped(c), clamp(limit) {
    const int64_t h = b.max_y - b.min_y;
    sat.assign(static_cast<size_t>((width + 1) * (h + 1)), 0u);
    for (int64_t y = 0; y < h; ++y) {
      uint32_t row = 0;
      for (int64_t x = 0; x < width; ++x) {
        row += values[y * width + x] != 0.0f ? 1u : 0u;
        sat[static_cast<size_t>((y + 1) * (width + 1) + x + 1)] = sat[static_cast<size_t>(y * (width + 1) + x + 1)] + row;
      }
    }
  }
  uint32_t at(int64_t x, int64_t y) const { return sat[static_cast<size_t>(y * (width + 1) + x)]; }

  Action classify(int level, int64_t bx, int64_t by, bool uniform, double value) const {
    const Action keep = clamped ? KeepOrSnap(uniform, value, clamp, kAtClampRelTolerance * clamp) : Action{};
    const int64_t size = int64_t{1} << level;
    const int64_t x0 = std::max(bx, bounds.min_x) - bounds.min_x, x1 = std::min(bx + size, bounds.max_x) - bounds.min_x;
    const int64_t y0 = std::max(by, bounds.min_y) - bounds.min_y, y1 = std::min(by + size, bounds.max_y) - bounds.min_y;
    if (x0 >= x1 || y0 >= y1) return keep;
    const uint32_t count = at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
    return count == 0 ? keep : Action{Action::kRecurse, 0.0};
  }
  bool cell(int64_t ix, int64_t iy, double& v) const {
    if (clamped) v = SnapToClamp(v, clamp, kAtClampRelTolerance * clamp);
    if (ix < bounds.min_x || ix >= bounds.max_x || iy < bounds.min_y || iy >= bounds.max_y) return false;
    const float u = values[(iy - bounds.min_y) * width + (ix - bounds.min_x)];
    if (u == 0.0f) return false;
    v = clamped ? std::clamp(v + u, -clamp, clamp) : v + u;
    return true;
  }
};

struct RasterPolicy {
  const PolarFootprint& footprint;
  double cell_m;
  RasterAlgorithm algorithm;
  double clamp;
  double tolerance;
  RasterStats& stats;

  Action classify(int level, int64_t bx, int64_t by, bool uniform, double value) {
    // A 2x2 block is cheaper to evaluate than to classify.
    if (level == 1) return {Action::kRecurse, 0.0};
    ++stats.blocks_visited;
    const double size = static_cast<double>(int64_t{1} << level);
    // The block's sample points: the centres of its cells.
    const BlockClassification k = footprint.classify((bx + 0.5) * cell_m, (by + 0.5) * cell_m,
                                                     (bx + size - 0.5) * cell_m, (by + size - 0.5) * cell_m);
    const bool lazy = algorithm == RasterAlgorithm::kLazy;
    if (k.kind == BlockKind::kZero) return lazy ? KeepOrSnap(uniform, value, clamp, tolerance) : Action{};
    if (k.kind == BlockKind::kMixed) return {Action::kRecurse, 0.0};
    if (lazy) {
      if (uniform) {
        // Already at the bound the update pushes towards: nothing to refine (the value is
        // only snapped onto the bound).
        if ((value <= -clamp + tolerance && k.hi <= 0.0f) || (value >= clamp - tolerance && k.lo >= 0.0f)) {
          ++stats.lazy_stops;
          return KeepOrSnap(uniform, value, clamp, tolerance);
        }
        if (k.kind == BlockKind::kUniform) {
          ++stats.uniform_updates;
          return {Action::kSetUniform, std::clamp(value + k.lo, -clamp, clamp)};
        }
      }
      return {Action::kRecurse, 0.0};
    }
    if (k.kind == BlockKind::kUniform) {
      ++stats.uniform_updates;
      return uniform ? Action{Action::kSetUniform, value + k.lo} : Action{Action::kShift, k.lo};
    }
    return {Action::kRecurse, 0.0};
  }
  bool cell(int64_t ix, int64_t iy, double& v) {
    ++stats.cells_evaluated;
    if (algorithm == RasterAlgorithm::kLazy) v = SnapToClamp(v, clamp, tolerance);
    const float u = footprint.valueAt((ix + 0.5) * cell_m, (iy + 0.5) * cell_m);
    if (u == 0.0f) return false;
    v = algorithm == RasterAlgorithm::kLazy ? std::clamp(v + u, -clamp, clamp) : v + u;
    return true;
  }
};

}  // namespace

// =======================================================================================
// WaveletMap: construction, growth, updates

WaveletMap::WaveletMap(WaveletMapOptions options) : cell_m_(options.cell_m) { TESSERA_CHECK(options.validate().ok()); }

CellBounds WaveletMap::rootBounds() const {
  const int64_t h = int64_t{1} << (root_level_ - 1);
  return {-h, -h, h, h};
}

Status WaveletMap::ensureCovers(const CellBounds& b) {
  const int64_t limit = int64_t{1} << (kMaxRootLevel - 1);
  if (b.min_x < -limit || b.min_y < -limit || b.max_x > limit || b.max_y > limit)
    return MakeError(ErrorKind::kOutOfRange, "cells [" + std::to_string(b.min_x) + ", " + std::to_string(b.max_x) +
                                                 ") x [" + std::to_string(b.min_y) + ", " + std::to_string(b.max_y) +
                                                 ") lie beyond the largest map (|index| <= 2^" +
                                                 std::to_string(kMaxRootLevel - 1) + ")");
  for (;;) {
    const CellBounds r = rootBounds();
    if (b.min_x >= r.min_x && b.min_y >= r.min_y && b.max_x <= r.max_x && b.max_y <= r.max_y) return OkStatus();
    grow();
  }
}

void WaveletMap::grow() {
  const int L = root_level_;
  TESSERA_CHECK(L < kMaxRootLevel);
  double cs[4];
  Inverse(root_scaling_, root_.d, cs);
  InnerNode fresh[4];
  double fresh_s[4];
  uint8_t root_mask = 0;
  for (int q = 0; q < 4; ++q) {
    // The old child q sits in the corner of new child q that faces the origin.
    const int sub = 3 - q;
    InnerNode& n = fresh[q];
    const bool present = root_.child_mask & (1u << q);
    double c[4] = {0.0, 0.0, 0.0, 0.0};
    c[sub] = cs[q];
    double d[3];
    Forward(c, fresh_s[q], d);
    for (int k = 0; k < 3; ++k) n.d[k] = static_cast<float>(d[k]);
    const uint32_t old_index = root_.children + static_cast<uint32_t>(Rank(root_.child_mask, q));
    if (L == 2) {
      n.observed = static_cast<uint16_t>(((root_.observed >> (4 * q)) & 0xF) << (4 * sub));
      if (present) {
        const FineNode old = fine_.slots[old_index];
        n.children = fine_.allocate(1);
        fine_.slots[n.children] = old;
        n.child_mask = static_cast<uint8_t>(1u << sub);
      }
      n.observed_count = static_cast<uint32_t>(Popcount(n.observed));
    } else {
      if (present) {
        const InnerNode old = inner_.slots[old_index];
        n.children = inner_.allocate(1);
        inner_.slots[n.children] = old;
        n.child_mask = static_cast<uint8_t>(1u << sub);
        n.observed_count = old.observed_count;
      } else if (root_.observed & (1u << q)) {
        n.observed = static_cast<uint16_t>(1u << sub);
        n.observed_count = static_cast<uint32_t>(CellsAt(L - 1));
      }
    }
    if (L > 15) n.observed_count = 0;
    if (!PrunableInner(n, L)) root_mask |= static_cast<uint8_t>(1u << q);
  }
  if (root_.child_mask != 0) {
    if (L == 2) fine_.release(root_.children, Popcount(root_.child_mask));
    else inner_.release(root_.children, Popcount(root_.child_mask));
  }
  InnerNode root;
  if (root_mask != 0) {
    root.children = inner_.allocate(Popcount(root_mask));
    root.child_mask = root_mask;
    int k = 0;
    for (int q = 0; q < 4; ++q)
      if (root_mask & (1u << q)) inner_.slots[root.children + static_cast<uint32_t>(k++)] = fresh[q];
  }
  // A pruned fresh child holds 3 unobserved quarters, so it is wholly unobserved.
  root.observed = 0;
  double s, d[3];
  Forward(fresh_s, s, d);
  for (int k = 0; k < 3; ++k) root.d[k] = static_cast<float>(d[k]);
  root_ = root;
  root_level_ = L + 1;
  if (root_level_ <= 15) {
    uint64_t c = 0;
    for (int q = 0; q < 4; ++q) c += fresh[q].observed_count;
    root_.observed_count = static_cast<uint32_t>(c);
  }
  root_scaling_ = static_cast<float>(s);
}

namespace {
Status ValidatePatch(const CellBounds& b, const float* values) {
  if (b.empty()) return MakeError(ErrorKind::kInvalidArgument, "patch bounds are empty");
  if (values == nullptr) return MakeError(ErrorKind::kInvalidArgument, "patch values are null");
  const int64_t limit = int64_t{1} << 40;
  if (b.max_x - b.min_x > (int64_t{1} << 20) || b.max_y - b.min_y > (int64_t{1} << 20) ||
      (b.max_x - b.min_x) * (b.max_y - b.min_y) > (int64_t{1} << 31) || std::abs(b.min_x) > limit ||
      std::abs(b.min_y) > limit)
    return MakeError(ErrorKind::kOutOfRange, "patch is larger than 2^31 cells or 2^20 a side");
  const int64_t n = (b.max_x - b.min_x) * (b.max_y - b.min_y);
  for (int64_t i = 0; i < n; ++i)
    if (!std::isfinite(values[i]))
      return MakeError(ErrorKind::kInvalidArgument, "patch value " + std::to_string(i) + " is not finite");
  return OkStatus();
}
}  // namespace

Status WaveletMap::addDelta(int64_t ix, int64_t iy, float delta) {
  if (!std::isfinite(delta)) return MakeError(ErrorKind::kInvalidArgument, "delta is not finite");
  if (delta == 0.0f) return OkStatus();
  const int64_t limit = int64_t{1} << 40;
  if (std::abs(ix) > limit || std::abs(iy) > limit)
    return MakeError(ErrorKind::kOutOfRange, "cell index beyond 2^40");
  return addPatch({ix, iy, ix + 1, iy + 1}, &delta);
}

Status WaveletMap::addPatch(const CellBounds& bounds, const float* deltas) {
  if (auto s = ValidatePatch(bounds, deltas); !s) return s;
  if (auto s = ensureCovers(bounds); !s) return s;
  PatchPolicy p(bounds, deltas, false, 0.0);
  Updater<PatchPolicy>{*this, p}.run();
  return OkStatus();
}

Status WaveletMap::fusePatch(const CellBounds& bounds, const float* updates, float clamp_log_odds) {
  if (!std::isfinite(clamp_log_odds) || !(clamp_log_odds > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (auto s = ValidatePatch(bounds, updates); !s) return s;
  if (auto s = ensureCovers(bounds); !s) return s;
  PatchPolicy p(bounds, updates, true, clamp_log_odds);
  Updater<PatchPolicy>{*this, p}.run();
  return OkStatus();
}

Status WaveletMap::rasterize(const PolarModel& model, const Pose2& T_world_sensor, const RasterOptions& options,
                             RasterStats* stats) {
  if (auto s = options.validate(); !s) return s;
  auto footprint = PolarFootprint::Create(model, T_world_sensor);
  if (!footprint) return footprint.error();
  const CellBounds b = footprint->cellBounds(cell_m_);
  if (b.empty()) return OkStatus();
  if (auto s = ensureCovers(b); !s) return s;
  RasterStats local;
  RasterPolicy p{*footprint, cell_m_, options.algorithm, options.clamp_log_odds,
                 kAtClampRelTolerance * options.clamp_log_odds, local};
  Updater<RasterPolicy>{*this, p}.run();
  if (stats != nullptr) *stats = local;
  return OkStatus();
}

// =======================================================================================
// Reads

float WaveletMap::cell(int64_t ix, int64_t iy) const {
  const CellBounds r = rootBounds();
  if (ix < r.min_x || ix >= r.max_x || iy < r.min_y || iy >= r.max_y) return 0.0f;
  double s = root_scaling_;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int level = root_level_;; --level) {
    const int64_t half = int64_t{1} << (level - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    s = ChildOf(s, n->d, q);
    bx += qx * half;
    by += qy * half;
    if (!(n->child_mask & (1u << q))) return static_cast<float>(s);
    const uint32_t idx = n->children + static_cast<uint32_t>(Rank(n->child_mask, q));
    if (level == 2) {
      const int j = static_cast<int>((ix - bx) + 2 * (iy - by));
      return static_cast<float>(ChildOf(s, fine_.slots[idx].d, j));
    }
    n = &inner_.slots[idx];
  }
}

bool WaveletMap::observed(int64_t ix, int64_t iy) const {
  const CellBounds r = rootBounds();
  if (ix < r.min_x || ix >= r.max_x || iy < r.min_y || iy >= r.max_y) return false;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int level = root_level_;; --level) {
    const int64_t half = int64_t{1} << (level - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    bx += qx * half;
    by += qy * half;
    if (level == 2) {
      const int j = static_cast<int>((ix - bx) + 2 * (iy - by));
      return (n->observed >> (4 * q + j)) & 1u;
    }
    if (!(n->child_mask & (1u << q))) return (n->observed >> q) & 1u;
    n = &inner_.slots[n->children + static_cast<uint32_t>(Rank(n->child_mask, q))];
  }
}

std::array<float, 3> WaveletMap::details(int level, int64_t jx, int64_t jy) const {
  if (level < 1 || level >= root_level_) return {0.0f, 0.0f, 0.0f};
  const CellBounds r = rootBounds();
  // The block's first cell; outside the root there is nothing.
  if (jx < (r.min_x >> level) || jx >= (r.max_x >> level) || jy < (r.min_y >> level) || jy >= (r.max_y >> level))
    return {0.0f, 0.0f, 0.0f};
  const int64_t ix = jx << level, iy = jy << level;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int lv = root_level_; lv > level; --lv) {
    const int64_t half = int64_t{1} << (lv - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    bx += qx * half;
    by += qy * half;
    if (!(n->child_mask & (1u << q))) return {0.0f, 0.0f, 0.0f};
    const uint32_t idx = n->children + static_cast<uint32_t>(Rank(n->child_mask, q));
    if (lv == 2) {
      const FineNode& f = fine_.slots[idx];
      return {f.d[0], f.d[1], f.d[2]};
    }
    n = &inner_.slots[idx];
  }
  return {n->d[0], n->d[1], n->d[2]};
}

// Read-only walks over the tree.
struct MapWalker {
  const WaveletMap& m;

  uint64_t count(const InnerNode& n, int level) const {
    if (level <= 15) return n.observed_count;
    uint64_t c = 0;
    for (int q = 0; q < 4; ++q) {
      if (n.child_mask & (1u << q))
        c += count(m.inner_.slots[n.children + static_cast<uint32_t>(Rank(n.child_mask, q))], level - 1);
      else if (n.observed & (1u << q))
        c += CellsAt(level - 1);
    }
    return c;
  }

  // readLevel for target level t < root level.
  struct Target {
    int t;
    CellBounds region;
    float* out;
    float* frac;
    int64_t width;
  };
  void put(const Target& g, int64_t jx, int64_t jy, double v, double f) const {
    const size_t i = static_cast<size_t>((jy - g.region.min_y) * g.width + (jx - g.region.min_x));
    g.out[i] = static_cast<float>(v);
    if (g.frac != nullptr) g.frac[i] = static_cast<float>(f);
  }
  // Fills the level-t blocks of a uniform block of `level` at (bx, by) that the region holds.
  void fillUniform(const Target& g, int level, int64_t bx, int64_t by, double v, bool obs) const {
    const int64_t n = int64_t{1} << (level - g.t);
    const int64_t jx0 = std::max(bx >> g.t, g.region.min_x), jx1 = std::min((bx >> g.t) + n, g.region.max_x);
    const int64_t jy0 = std::max(by >> g.t, g.region.min_y), jy1 = std::min((by >> g.t) + n, g.region.max_y);
    for (int64_t jy = jy0; jy < jy1; ++jy)
      for (int64_t jx = jx0; jx < jx1; ++jx) put(g, jx, jy, v, obs ? 1.0 : 0.0);
  }
  bool meets(const Target& g, int level, int64_t bx, int64_t by) const {
    const int64_t n = int64_t{1} << std::max(level - g.t, 0);
    const int64_t jx = bx >> g.t, jy = by >> g.t;
    return jx < g.region.max_x && jx + n > g.region.min_x && jy < g.region.max_y && jy + n > g.region.min_y;
  }
  void read(const Target& g, const InnerNode& n, int level, int64_t bx, int64_t by, double s) const {
    double cs[4];
    Inverse(s, n.d, cs);
    const int64_t half = int64_t{1} << (level - 1);
    const int cl = level - 1;
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
      if (!meets(g, cl, cbx, cby)) continue;
      const bool present = n.child_mask & (1u << q);
      const uint32_t idx = present ? n.children + static_cast<uint32_t>(Rank(n.child_mask, q)) : 0;
      if (level == 2) {
        const unsigned nibble = (n.observed >> (4 * q)) & 0xFu;
        if (g.t == 1) {
          put(g, cbx >> 1, cby >> 1, cs[q], Popcount(nibble) / 4.0);
        } else if (!present) {
          fillUniform(g, 1, cbx, cby, cs[q], nibble == 0xF);
        } else {
          double c[4];
          Inverse(cs[q], m.fine_.slots[idx].d, c);
          for (int j = 0; j < 4; ++j) {
            const int64_t ix = cbx + (j & 1), iy = cby + (j >> 1);
            if (ix >= g.region.min_x && ix < g.region.max_x && iy >= g.region.min_y && iy < g.region.max_y)
              put(g, ix, iy, c[j], (nibble >> j) & 1u);
          }
        }
        continue;
      }
      if (!present) {
        fillUniform(g, cl, cbx, cby, cs[q], (n.observed >> q) & 1u);
      } else if (cl == g.t) {
        put(g, cbx >> g.t, cby >> g.t, cs[q],
            static_cast<double>(count(m.inner_.slots[idx], cl)) / static_cast<double>(CellsAt(cl)));
      } else {
        read(g, m.inner_.slots[idx], cl, cbx, cby, cs[q]);
      }
    }
  }
};

int64_t WaveletMap::observedCount() const { return static_cast<int64_t>(MapWalker{*this}.count(root_, root_level_)); }

Status WaveletMap::readLevel(int level, const CellBounds& region, float* out, float* observed_fraction) const {
  if (level < 0 || level > 62) return MakeError(ErrorKind::kInvalidArgument, "level must be in [0, 62]");
  if (region.empty()) return MakeError(ErrorKind::kInvalidArgument, "region is empty");
  if (out == nullptr) return MakeError(ErrorKind::kInvalidArgument, "out is null");
  const int64_t w = region.max_x - region.min_x, h = region.max_y - region.min_y;
  if (w > (int64_t{1} << 31) || h > (int64_t{1} << 31) || w * h > (int64_t{1} << 40))
    return MakeError(ErrorKind::kOutOfRange, "region is too large");
  const size_t count = static_cast<size_t>(w * h);
  std::fill(out, out + count, 0.0f);
  if (observed_fraction != nullptr) std::fill(observed_fraction, observed_fraction + count, 0.0f);
  MapWalker walker{*this};
  const int L = root_level_;
  const int64_t o = -(int64_t{1} << (L - 1));
  if (level >= L) {
    // Each root child (aligned, level L - 1) lies inside exactly one block of this level.
    double cs[4];
    Inverse(root_scaling_, root_.d, cs);
    const int64_t half = int64_t{1} << (L - 1);
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = o + (q & 1) * half, cby = o + (q >> 1) * half;
      const int64_t jx = cbx >> std::min(level, 62), jy = cby >> std::min(level, 62);
      if (jx < region.min_x || jx >= region.max_x || jy < region.min_y || jy >= region.max_y) continue;
      uint64_t c = 0;
      if (root_.child_mask & (1u << q)) {
        const uint32_t idx = root_.children + static_cast<uint32_t>(Rank(root_.child_mask, q));
        c = L == 2 ? static_cast<uint64_t>(Popcount((root_.observed >> (4 * q)) & 0xFu))
                   : walker.count(inner_.slots[idx], L - 1);
      } else if (L == 2) {
        c = static_cast<uint64_t>(Popcount((root_.observed >> (4 * q)) & 0xFu));
      } else if (root_.observed & (1u << q)) {
        c = CellsAt(L - 1);
      }
      const size_t i = static_cast<size_t>((jy - region.min_y) * w + (jx - region.min_x));
      out[i] += static_cast<float>(std::ldexp(cs[q], -2 * (level - (L - 1))));
      if (observed_fraction != nullptr)
        observed_fraction[i] += static_cast<float>(std::ldexp(static_cast<double>(c), -2 * level));
    }
    return OkStatus();
  }
  MapWalker::Target g{level, region, out, observed_fraction, w};
  walker.read(g, root_, L, o, o, root_scaling_);
  return OkStatus();
}

// =======================================================================================
// Maintenance

struct MapWalkerMut {
  WaveletMap& m;
  int64_t removed = 0;

  void prune(InnerNode& node, int level) {
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q)
        if ((mask & (1u << q)) && PrunableFine(kids[q], (node.observed >> (4 * q)) & 0xFu)) {
          mask &= static_cast<uint8_t>(~(1u << q));
          ++removed;
        }
      StoreGroup(m.fine_, node, mask, kids);
      return;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      if (!(mask & (1u << q))) continue;
      prune(kids[q], level - 1);
      if (PrunableInner(kids[q], level - 1)) {
        mask &= static_cast<uint8_t>(~(1u << q));
        if (kids[q].observed != 0) node.observed |= static_cast<uint16_t>(1u << q);
        ++removed;
      }
    }
    StoreGroup(m.inner_, node, mask, kids);
  }

  // Zeroes small details; returns the largest path sum of dropped |d| below `node`.
  double compress(InnerNode& node, int level, float threshold, double acc, int64_t& dropped) {
    auto drop = [&](float d[3]) {
      double sum = 0.0;
      for (int k = 0; k < 3; ++k)
        if (d[k] != 0.0f && std::abs(d[k]) < threshold) {
          sum += std::abs(d[k]);
          d[k] = 0.0f;
          ++dropped;
        }
      return sum;
    };
    acc += drop(node.d);
    double worst = acc;
    if (node.child_mask == 0) return worst;
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      for (int q = 0; q < 4; ++q)
        if (node.child_mask & (1u << q)) worst = std::max(worst, acc + drop(kids[q].d));
      StoreGroup(m.fine_, node, node.child_mask, kids);
      return worst;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    for (int q = 0; q < 4; ++q)
      if (node.child_mask & (1u << q)) worst = std::max(worst, compress(kids[q], level - 1, threshold, acc, dropped));
    StoreGroup(m.inner_, node, node.child_mask, kids);
    return worst;
  }

  // Copies the subtree of `node` into fresh pools (depth-first).
  void copy(InnerNode& node, int level, WaveletMap::Pool<InnerNode>& inner, WaveletMap::Pool<FineNode>& fine) {
    if (node.child_mask == 0) return;
    const int k = Popcount(node.child_mask);
    if (level == 2) {
      const uint32_t first = fine.allocate(k);
      for (int i = 0; i < k; ++i) fine.slots[first + static_cast<uint32_t>(i)] = m.fine_.slots[node.children + static_cast<uint32_t>(i)];
      node.children = first;
      return;
    }
    const uint32_t first = inner.allocate(k);
    for (int i = 0; i < k; ++i) inner.slots[first + static_cast<uint32_t>(i)] = m.inner_.slots[node.children + static_cast<uint32_t>(i)];
    node.children = first;
    for (int i = 0; i < k; ++i) {
      InnerNode child = inner.slots[first + static_cast<uint32_t>(i)];
      copy(child, level - 1, inner, fine);
      inner.slots[first + static_cast<uint32_t>(i)] = child;
    }
  }
};

int64_t WaveletMap::prune() {
  MapWalkerMut w{*this};
  w.prune(root_, root_level_);
  return w.removed;
}

Expected<CompressStats> WaveletMap::compress(float threshold) {
  if (!std::isfinite(threshold) || threshold < 0.0f)
    return MakeError(ErrorKind::kInvalidArgument, "threshold must be finite and >= 0");
  CompressStats stats;
  MapWalkerMut w{*this};
  stats.max_error_bound = w.compress(root_, root_level_, threshold, 0.0, stats.details_dropped);
  stats.nodes_removed = prune();
  // Counts are unchanged (observed bits are not touched), so nothing to recount.
  return stats;
}

void WaveletMap::compact() {
  Pool<InnerNode> inner;
  Pool<FineNode> fine;
  inner.slots.reserve(inner_.live);
  fine.slots.reserve(fine_.live);
  MapWalkerMut w{*this};
  w.copy(root_, root_level_, inner, fine);
  inner_ = std::move(inner);
  fine_ = std::move(fine);
}

size_t WaveletMap::nodeCount() const { return 1 + inner_.live + fine_.live; }

std::vector<size_t> WaveletMap::nodeCountsByLevel() const {
  std::vector<size_t> counts(static_cast<size_t>(root_level_) + 1, 0);
  counts[static_cast<size_t>(root_level_)] = 1;
  struct Walk {
    const WaveletMap& m;
    std::vector<size_t>& counts;
    void visit(const InnerNode& n, int level) {
      const int k = Popcount(n.child_mask);
      counts[static_cast<size_t>(level - 1)] += static_cast<size_t>(k);
      if (level == 2) return;
      for (int i = 0; i < k; ++i) visit(m.inner_.slots[n.children + static_cast<uint32_t>(i)], level - 1);
    }
  };
  Walk{*this, counts}.visit(root_, root_level_);
  return counts;
}

size_t WaveletMap::bytesUsed() const { return sizeof(*this) + inner_.bytes() + fine_.bytes(); }

// =======================================================================================
// Persistence

namespace {

constexpr uint8_t kMagic[4] = {'T', 'W', 'V', 'M'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 4 + 4 + 8 + 4 + 4 + 8 + 8;
constexpr size_t kInnerRecordBytes = 1 + 2 + 12;
constexpr size_t kFineRecordBytes = 12;
constexpr size_t kCrcBytes = 4;

// CRC-32 (IEEE 802.3) from zlib, already a dependency (libpng's).
uint32_t Crc32(const uint8_t* p, size_t n) { return static_cast<uint32_t>(crc32_z(0, p, n)); }

struct Writer {
  std::vector<uint8_t>& out;
  void u8(uint8_t v) { out.push_back(v); }
  void u16(uint16_t v) {
    for (int i = 0; i < 2; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void u32(uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void u64(uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void f32(float v) { u32(std::bit_cast<uint32_t>(v)); }
  void f64(double v) { u64(std::bit_cast<uint64_t>(v)); }
};

struct Reader {
  std::span<const uint8_t> in;
  size_t pos = 0;
  uint64_t le(int bytes) {
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(in[pos + static_cast<size_t>(i)]) << (8 * i);
    pos += static_cast<size_t>(bytes);
    return v;
  }
  uint8_t u8() { return static_cast<uint8_t>(le(1)); }
  uint16_t u16() { return static_cast<uint16_t>(le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(le(4)); }
  uint64_t u64() { return le(8); }
  float f32() { return std::bit_cast<float>(u32()); }
  double f64() { return std::bit_cast<double>(u64()); }
};

bool CoefficientOk(float v) { return std::isfinite(v) && std::abs(v) <= WaveletMap::kMaxAbsCoefficient; }

}  // namespace

struct MapCodec {
  static void writeInner(const WaveletMap& m, Writer& w, const InnerNode& n, int level) {
    w.u8(n.child_mask);
    w.u16(n.observed);
    for (float d : n.d) w.f32(d);
    for (int q = 0, k = 0; q < 4; ++q) {
      if (!(n.child_mask & (1u << q))) continue;
      const uint32_t idx = n.children + static_cast<uint32_t>(k++);
      if (level == 2) {
        for (float d : m.fine_.slots[idx].d) w.f32(d);
      } else {
        writeInner(m, w, m.inner_.slots[idx], level - 1);
      }
    }
  }

  struct Parser {
    Reader& r;
    WaveletMap& m;
    uint64_t inner_left, fine_left;
    size_t nodes_end;
    std::string error;
    ErrorKind kind = ErrorKind::kInconsistent;

    bool fail(ErrorKind k, std::string msg) {
      if (error.empty()) {
        kind = k;
        error = std::move(msg) + " (byte " + std::to_string(r.pos) + ")";
      }
      return false;
    }
    bool readDetails(float d[3]) {
      for (int k = 0; k < 3; ++k) {
        d[k] = r.f32();
        if (!CoefficientOk(d[k])) return fail(ErrorKind::kOutOfRange, "detail coefficient not finite or too large");
      }
      return true;
    }
    bool parseInner(InnerNode& n, int level, bool is_root) {
      if (inner_left == 0 || r.pos + kInnerRecordBytes > nodes_end)
        return fail(ErrorKind::kInconsistent, "more inner nodes than declared");
      --inner_left;
      n = InnerNode{};
      n.child_mask = r.u8();
      n.observed = r.u16();
      if (!readDetails(n.d)) return false;
      if (n.child_mask > 0xF) return fail(ErrorKind::kInconsistent, "child mask has bits above 4");
      if (level == 2) {
        for (int q = 0; q < 4; ++q) {
          const unsigned nib = (n.observed >> (4 * q)) & 0xFu;
          if (!(n.child_mask & (1u << q)) && nib != 0 && nib != 0xF)
            return fail(ErrorKind::kInconsistent, "pruned block is partly observed");
        }
      } else {
        if (n.observed > 0xF) return fail(ErrorKind::kInconsistent, "observed bits above 4 on a coarse node");
        if (n.observed & n.child_mask) return fail(ErrorKind::kInconsistent, "observed bit set for a present child");
      }
      if (!is_root && PrunableInner(n, level)) return fail(ErrorKind::kInconsistent, "prunable node stored");
      const int k = Popcount(n.child_mask);
      if (k == 0) {
        n.observed_count = level <= 15 ? static_cast<uint32_t>(level == 2 ? Popcount(n.observed) : Popcount(n.observed) * CellsAt(level - 1)) : 0;
        return true;
      }
      if (level == 2) {
        FineNode kids[4];
        for (int q = 0; q < 4; ++q) {
          if (!(n.child_mask & (1u << q))) continue;
          if (fine_left == 0 || r.pos + kFineRecordBytes > nodes_end)
            return fail(ErrorKind::kInconsistent, "more finest nodes than declared");
          --fine_left;
          if (!readDetails(kids[q].d)) return false;
          if (PrunableFine(kids[q], (n.observed >> (4 * q)) & 0xFu))
            return fail(ErrorKind::kInconsistent, "prunable finest node stored");
        }
        const uint8_t mask = n.child_mask;
        n.child_mask = 0;
        StoreGroup(m.fine_, n, mask, kids);
        n.observed_count = static_cast<uint32_t>(Popcount(n.observed));
        return true;
      }
      InnerNode kids[4];
      for (int q = 0; q < 4; ++q)
        if ((n.child_mask & (1u << q)) && !parseInner(kids[q], level - 1, false)) return false;
      const uint8_t mask = n.child_mask;
      n.child_mask = 0;
      StoreGroup(m.inner_, n, mask, kids);
      RecountInner(n, level, kids);
      return true;
    }
  };

  static Expected<WaveletMap> parse(std::span<const uint8_t> bytes) {
    if (bytes.size() < kHeaderBytes + kInnerRecordBytes + kCrcBytes)
      return MakeError(ErrorKind::kParse, "wavelet map: " + std::to_string(bytes.size()) + " bytes is too short");
    if (std::memcmp(bytes.data(), kMagic, 4) != 0) return MakeError(ErrorKind::kParse, "wavelet map: bad magic");
    Reader r{bytes, 4};
    const uint32_t version = r.u32();
    if (version != kVersion)
      return MakeError(ErrorKind::kParse, "wavelet map: unsupported version " + std::to_string(version));
    const double cell_m = r.f64();
    const uint32_t root_level = r.u32();
    const float root_scaling = r.f32();
    const uint64_t inner_count = r.u64(), fine_count = r.u64();
    WaveletMapOptions options{cell_m};
    if (!options.validate()) return MakeError(ErrorKind::kOutOfRange, "wavelet map: cell size out of range");
    if (root_level < WaveletMap::kMinRootLevel || root_level > WaveletMap::kMaxRootLevel)
      return MakeError(ErrorKind::kOutOfRange, "wavelet map: root level " + std::to_string(root_level) + " out of range");
    if (!CoefficientOk(root_scaling))
      return MakeError(ErrorKind::kOutOfRange, "wavelet map: root scaling not finite or too large");
    const size_t body = bytes.size() - kHeaderBytes - kCrcBytes;
    if (inner_count == 0 || inner_count > body / kInnerRecordBytes || fine_count > body / kFineRecordBytes ||
        inner_count * kInnerRecordBytes + fine_count * kFineRecordBytes != body)
      return MakeError(ErrorKind::kInconsistent, "wavelet map: node counts do not match the size");
    WaveletMap m(options);
    m.root_level_ = static_cast<int>(root_level);
    m.root_scaling_ = root_scaling;
    m.inner_.slots.reserve(static_cast<size_t>(inner_count - 1));
    m.fine_.slots.reserve(static_cast<size_t>(fine_count));
    Parser p{r, m, inner_count, fine_count, bytes.size() - kCrcBytes, {}};
    InnerNode root;
    if (!p.parseInner(root, m.root_level_, true)) return MakeError(p.kind, "wavelet map: " + p.error);
    if (p.inner_left != 0 || p.fine_left != 0 || r.pos != p.nodes_end)
      return MakeError(ErrorKind::kInconsistent, "wavelet map: fewer nodes than declared");
    const uint32_t crc = Reader{bytes, p.nodes_end}.u32();
    if (crc != Crc32(bytes.data(), p.nodes_end)) return MakeError(ErrorKind::kParse, "wavelet map: checksum mismatch");
    m.root_ = root;
    return m;
  }
};

std::vector<uint8_t> WaveletMap::serialize() const {
  std::vector<uint8_t> out;
  out.reserve(kHeaderBytes + (1 + inner_.live) * kInnerRecordBytes + fine_.live * kFineRecordBytes + kCrcBytes);
  Writer w{out};
  for (uint8_t c : kMagic) w.u8(c);
  w.u32(kVersion);
  w.f64(cell_m_);
  w.u32(static_cast<uint32_t>(root_level_));
  w.f32(root_scaling_);
  w.u64(1 + inner_.live);
  w.u64(fine_.live);
  MapCodec::writeInner(*this, w, root_, root_level_);
  w.u32(Crc32(out.data(), out.size()));
  return out;
}

Expected<WaveletMap> WaveletMap::Deserialize(std::span<const uint8_t> bytes) { return MapCodec::parse(bytes); }

}  // namespace tessera
