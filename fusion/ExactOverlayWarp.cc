#include "fusion/ExactOverlayWarp.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/Check.h"

namespace tessera {

// Named, not anonymous: ExactOverlayWarp::Table (external linkage) holds Vecs.
namespace exact_overlay {
struct Vec {
  double x, y;
};
}  // namespace exact_overlay

namespace {

using exact_overlay::Vec;

double Coord(const Vec& v, int axis) { return axis == 0 ? v.x : v.y; }

// Area between n chords and the arc they cut, on an arc of radius r spanning phi.
double ChordSegmentsArea(double r, double phi, int n) {
  const double a = phi / n;
  // a - sin(a) cancels catastrophically for small a: its series instead.
  const double a_minus_sin = a < 1e-3 ? a * a * a / 6.0 * (1.0 - a * a / 20.0) : a - std::sin(a);
  return n * 0.5 * r * r * a_minus_sin;
}

// The point where segment ab crosses coord(axis) = c. The endpoints are ordered
// first, so the two polygons sharing an edge (in opposite directions) get the same
// bits and their pieces still tile.
Vec Cross(Vec a, Vec b, int axis, double c) {
  if (a.x > b.x || (a.x == b.x && a.y > b.y)) std::swap(a, b);
  if (axis == 0) {
    const double t = (c - a.x) / (b.x - a.x);
    return {c, a.y + t * (b.y - a.y)};
  }
  const double t = (c - a.y) / (b.y - a.y);
  return {a.x + t * (b.x - a.x), c};
}

// Sutherland–Hodgman against both half-planes of coord(axis) = c at once.
void Split(const std::vector<Vec>& in, int axis, double c, std::vector<Vec>& below, std::vector<Vec>& above) {
  below.clear();
  above.clear();
  const size_t n = in.size();
  for (size_t k = 0; k < n; ++k) {
    const Vec& a = in[k];
    const Vec& b = in[k + 1 == n ? 0 : k + 1];
    const double da = Coord(a, axis) - c, db = Coord(b, axis) - c;
    if (da <= 0.0) below.push_back(a);
    if (da >= 0.0) above.push_back(a);
    if ((da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0)) {
      const Vec p = Cross(a, b, axis, c);
      below.push_back(p);
      above.push_back(p);
    }
  }
}

// Shoelace area, relative to `origin` so that large coordinates do not cancel.
double SignedArea(const std::vector<Vec>& p, Vec origin) {
  double s = 0.0;
  const size_t n = p.size();
  for (size_t k = 0; k < n; ++k) {
    const Vec& a = p[k];
    const Vec& b = p[k + 1 == n ? 0 : k + 1];
    s += (a.x - origin.x) * (b.y - origin.y) - (b.x - origin.x) * (a.y - origin.y);
  }
  return 0.5 * s;
}

void BoundsOf(const std::vector<Vec>& p, double& min_x, double& max_x, double& min_y, double& max_y) {
  min_x = max_x = p[0].x;
  min_y = max_y = p[0].y;
  for (const Vec& v : p) {
    min_x = std::min(min_x, v.x), max_x = std::max(max_x, v.x);
    min_y = std::min(min_y, v.y), max_y = std::max(max_y, v.y);
  }
}

bool SameGeometry(const BeamGeometry& a, const BeamGeometry& b) {
  return a.first_angle_rad == b.first_angle_rad && a.angle_increment_rad == b.angle_increment_rad &&
         a.beam_count == b.beam_count && a.beam_aperture_rad == b.beam_aperture_rad;
}
bool SameGeometry(const RadialGeometry& a, const RadialGeometry& b) {
  return a.first_range_m == b.first_range_m && a.cell_m == b.cell_m && a.cell_count == b.cell_count;
}

constexpr uint32_t kNotComputed = std::numeric_limits<uint32_t>::max();

}  // namespace

Status ExactOverlayWarpOptions::validate() const {
  if (!(max_relative_area_error > 0.0 && max_relative_area_error < 1.0))
    return MakeError(ErrorKind::kInvalidArgument, "max_relative_area_error must be in ]0, 1[");
  if (max_chords_per_arc < 1 || max_chords_per_arc > (1 << 20))
    return MakeError(ErrorKind::kInvalidArgument, "max_chords_per_arc must be in 1..2^20");
  if (cache_entries < 1 || cache_entries > 64)
    return MakeError(ErrorKind::kInvalidArgument, "cache_entries must be in 1..64");
  return OkStatus();
}

// The overlay weights of one sensor geometry at one pose, filled polar cell by polar
// cell. Coordinates are local: relative to the lower-left corner of the world cell
// holding the sensor, so grid lines are k·cell_m exactly and stay small numbers.
struct ExactOverlayWarp::Table {
  using Vec = exact_overlay::Vec;
  struct Span {
    uint32_t begin = 0;
    uint32_t count = kNotComputed;
  };
  struct Weight {
    int32_t dx, dy;  // world cell = ref + (dx, dy)
    double w;
  };

  BeamGeometry beams;
  RadialGeometry radial;
  Pose2 T_world_sensor;
  double cell_m = 0.0;
  int64_t ref_x = 0, ref_y = 0;
  Vec sensor{0.0, 0.0};
  double phi = 0.0;                // angular width of every beam's footprint
  std::vector<double> lo, hi;      // per beam, sensor-frame edge angles, lo < hi
  std::vector<int> chords;         // per arc k = 0..cell_count (0: the arc is the apex)
  std::vector<std::vector<Span>> spans;  // per beam, per radial cell computed so far
  std::vector<Weight> weights;
  uint64_t* computed_counter = nullptr;

  // Unit vectors of the last few (beam, chord count) arcs, in the world's rotation.
  struct Units {
    int beam = -1, n = -1;
    std::vector<Vec> u;
  };
  std::array<Units, 4> units;
  size_t next_units = 0;
  std::vector<Vec> poly, rest, next, strip, srest, snext, piece;  // scratch

  bool matches(const BeamGeometry& b, const RadialGeometry& r, const Pose2& T, double c) const {
    return SameGeometry(beams, b) && SameGeometry(radial, r) && T_world_sensor.x_m == T.x_m &&
           T_world_sensor.y_m == T.y_m && T_world_sensor.yaw_rad == T.yaw_rad && cell_m == c;
  }

  double radius(int k) const { return radial.first_range_m + k * radial.cell_m; }

  const std::vector<Vec>& unitsOf(int b, int n) {
    for (const Units& c : units)
      if (c.beam == b && c.n == n) return c.u;
    Units& c = units[next_units];
    next_units = (next_units + 1) % units.size();
    c.beam = b;
    c.n = n;
    c.u.resize(static_cast<size_t>(n) + 1);
    const double yaw = T_world_sensor.yaw_rad, l = lo[static_cast<size_t>(b)], h = hi[static_cast<size_t>(b)];
    for (int j = 0; j <= n; ++j) {
      // The ends exactly, so that neighbouring beams share their edge vertices.
      const double a = (j == 0 ? l : j == n ? h : l + (h - l) * j / n) + yaw;
      c.u[static_cast<size_t>(j)] = {std::cos(a), std::sin(a)};
    }
    return c.u;
  }

  // Counter-clockwise: outer arc lo -> hi, then inner arc hi -> lo (or the apex).
  void buildPolygon(int b, int i) {
    poly.clear();
    const int n_out = chords[static_cast<size_t>(i) + 1], n_in = chords[static_cast<size_t>(i)];
    const double r_out = radius(i + 1), r_in = radius(i);
    {
      const std::vector<Vec>& u = unitsOf(b, n_out);
      for (const Vec& e : u) poly.push_back({sensor.x + r_out * e.x, sensor.y + r_out * e.y});
    }
    if (n_in == 0) {
      poly.push_back(sensor);
    } else {
      const std::vector<Vec>& u = unitsOf(b, n_in);
      for (size_t j = u.size(); j-- > 0;) poly.push_back({sensor.x + r_in * u[j].x, sensor.y + r_in * u[j].y});
    }
  }

  // Computes polar cell (b, i) unless its bounding box misses `region` (world cells);
  // returns false then. region == nullptr: always computes.
  bool ensure(int b, int i, const CellBounds* region) {
    std::vector<Span>& sp = spans[static_cast<size_t>(b)];
    if (sp.size() > static_cast<size_t>(i) && sp[static_cast<size_t>(i)].count != kNotComputed) return true;
    buildPolygon(b, i);
    double min_x, max_x, min_y, max_y;
    BoundsOf(poly, min_x, max_x, min_y, max_y);
    const int64_t kx0 = static_cast<int64_t>(std::floor(min_x / cell_m)), kx1 = static_cast<int64_t>(std::floor(max_x / cell_m));
    const int64_t ky0 = static_cast<int64_t>(std::floor(min_y / cell_m)), ky1 = static_cast<int64_t>(std::floor(max_y / cell_m));
    if (region != nullptr && (ref_x + kx1 < region->min_x || ref_x + kx0 >= region->max_x ||
                              ref_y + ky1 < region->min_y || ref_y + ky0 >= region->max_y))
      return false;
    if (sp.size() <= static_cast<size_t>(i)) sp.resize(static_cast<size_t>(i) + 1);
    const size_t begin = weights.size();
    const double inv_area = 1.0 / (cell_m * cell_m);
    rest = poly;
    for (int64_t kx = kx0; kx <= kx1; ++kx) {
      if (kx < kx1) {
        Split(rest, 0, static_cast<double>(kx + 1) * cell_m, strip, next);
        std::swap(rest, next);
      } else {
        std::swap(strip, rest);
      }
      if (strip.size() < 3) continue;
      double s_min_x, s_max_x, s_min_y, s_max_y;
      BoundsOf(strip, s_min_x, s_max_x, s_min_y, s_max_y);
      const int64_t sy0 = static_cast<int64_t>(std::floor(s_min_y / cell_m));
      const int64_t sy1 = static_cast<int64_t>(std::floor(s_max_y / cell_m));
      srest = strip;
      for (int64_t ky = sy0; ky <= sy1; ++ky) {
        if (ky < sy1) {
          Split(srest, 1, static_cast<double>(ky + 1) * cell_m, piece, snext);
          std::swap(srest, snext);
        } else {
          std::swap(piece, srest);
        }
        if (piece.size() < 3) continue;
        const double area = SignedArea(piece, {static_cast<double>(kx) * cell_m, static_cast<double>(ky) * cell_m});
        if (area <= 0.0) continue;  // a sliver along a cut line
        weights.push_back({static_cast<int32_t>(kx), static_cast<int32_t>(ky), area * inv_area});
      }
    }
    TESSERA_CHECK(weights.size() < kNotComputed);
    sp[static_cast<size_t>(i)] = {static_cast<uint32_t>(begin), static_cast<uint32_t>(weights.size() - begin)};
    ++*computed_counter;
    return true;
  }

  std::pair<const Weight*, const Weight*> weightsOf(int b, int i) const {
    const Span& s = spans[static_cast<size_t>(b)][static_cast<size_t>(i)];
    return {weights.data() + s.begin, weights.data() + s.begin + s.count};
  }
};

ExactOverlayWarp::ExactOverlayWarp(ExactOverlayWarpOptions options) : options_(options) {}
ExactOverlayWarp::~ExactOverlayWarp() = default;

Expected<ExactOverlayWarp::Table*> ExactOverlayWarp::table(const BeamGeometry& beams, const RadialGeometry& radial,
                                                           const Pose2& T_world_sensor, double cell_m) {
  if (auto s = options_.validate(); !s) return s.error();
  if (auto s = beams.validate(); !s) return s.error();
  if (auto s = radial.validate(); !s) return s.error();
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "non-finite T_world_sensor");
  if (!(cell_m >= 1e-4 && cell_m <= 100.0)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [1e-4, 100] m");
  for (auto it = tables_.begin(); it != tables_.end(); ++it) {
    if ((*it)->matches(beams, radial, T_world_sensor, cell_m)) {
      ++stats_.hits;
      tables_.splice(tables_.begin(), tables_, it);
      return tables_.front().get();
    }
  }
  ++stats_.misses;
  auto t = std::make_unique<Table>();
  t->beams = beams;
  t->radial = radial;
  t->T_world_sensor = T_world_sensor;
  t->cell_m = cell_m;
  t->computed_counter = &stats_.polar_cells_computed;
  t->ref_x = static_cast<int64_t>(std::floor(T_world_sensor.x_m / cell_m));
  t->ref_y = static_cast<int64_t>(std::floor(T_world_sensor.y_m / cell_m));
  t->sensor = {T_world_sensor.x_m - static_cast<double>(t->ref_x) * cell_m,
               T_world_sensor.y_m - static_cast<double>(t->ref_y) * cell_m};

  const int nb = beams.beam_count;
  const double step = std::abs(beams.angle_increment_rad);
  const bool tiling = nb > 1 && beams.beam_aperture_rad >= step * (1.0 - 1e-12);
  t->lo.resize(static_cast<size_t>(nb));
  t->hi.resize(static_cast<size_t>(nb));
  // Tiling edges come from one expression per edge, so beams b and b+1 share it bit for bit.
  auto edge = [&](int k) { return beams.first_angle_rad + (k - 0.5) * beams.angle_increment_rad; };
  for (int b = 0; b < nb; ++b) {
    double l, h;
    if (tiling) {
      l = edge(b), h = edge(b + 1);
    } else {
      l = beams.angleOf(b) - 0.5 * beams.beam_aperture_rad, h = beams.angleOf(b) + 0.5 * beams.beam_aperture_rad;
    }
    t->lo[static_cast<size_t>(b)] = std::min(l, h);
    t->hi[static_cast<size_t>(b)] = std::max(l, h);
  }
  t->phi = tiling ? step : beams.beam_aperture_rad;

  // Chords per arc: each arc may cost half the error budget of the smaller of its two cells.
  const int nc = radial.cell_count;
  t->chords.resize(static_cast<size_t>(nc) + 1);
  auto cell_area = [&](int i) { return 0.5 * t->phi * (t->radius(i + 1) * t->radius(i + 1) - t->radius(i) * t->radius(i)); };
  for (int k = 0; k <= nc; ++k) {
    const double r = t->radius(k);
    if (r == 0.0) {
      t->chords[static_cast<size_t>(k)] = 0;
      continue;
    }
    double a_min = std::numeric_limits<double>::infinity();
    if (k > 0) a_min = std::min(a_min, cell_area(k - 1));
    if (k < nc) a_min = std::min(a_min, cell_area(k));
    const double budget = 0.5 * options_.max_relative_area_error * a_min;
    const double guess = std::sqrt(r * r * t->phi * t->phi * t->phi / (12.0 * budget));
    if (!(guess <= options_.max_chords_per_arc + 1.0))
      return MakeError(ErrorKind::kOutOfRange, "the arc at " + std::to_string(r) + " m needs about " +
                                                   std::to_string(guess) + " chords to meet max_relative_area_error (" +
                                                   std::to_string(options_.max_relative_area_error) +
                                                   "); max_chords_per_arc is " +
                                                   std::to_string(options_.max_chords_per_arc));
    int n = std::max(1, static_cast<int>(std::ceil(guess)));
    while (n > 1 && ChordSegmentsArea(r, t->phi, n - 1) <= budget) --n;
    while (ChordSegmentsArea(r, t->phi, n) > budget) ++n;
    if (n > options_.max_chords_per_arc)
      return MakeError(ErrorKind::kOutOfRange, "the arc at " + std::to_string(r) + " m needs " + std::to_string(n) +
                                                   " chords; max_chords_per_arc is " +
                                                   std::to_string(options_.max_chords_per_arc));
    t->chords[static_cast<size_t>(k)] = n;
  }
  t->spans.resize(static_cast<size_t>(nb));

  tables_.push_front(std::move(t));
  while (tables_.size() > static_cast<size_t>(options_.cache_entries)) tables_.pop_back();
  return tables_.front().get();
}

Status ExactOverlayWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (static_cast<int64_t>(out.values.size()) != out.width() * out.height() || out.region.empty())
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  auto tab = table(model.beams(), model.radial(), T_world_sensor, out.cell_m);
  if (!tab) return tab.error();
  Table& t = **tab;
  const int64_t w = out.width();
  accumulator_.assign(out.values.size(), 0.0);

  // The patch's furthest corner from the sensor: polar cells whose polygon starts
  // beyond it cannot meet the patch.
  double reach2 = 0.0;
  for (int64_t cx : {out.region.min_x, out.region.max_x})
    for (int64_t cy : {out.region.min_y, out.region.max_y}) {
      const double ex = cx * out.cell_m - T_world_sensor.x_m, ey = cy * out.cell_m - T_world_sensor.y_m;
      reach2 = std::max(reach2, ex * ex + ey * ey);
    }
  const double reach = std::sqrt(reach2);

  for (int b = 0; b < model.beams().beam_count; ++b) {
    const float* f = model.beam(b);
    const int extent = model.extent(b);  // the model's informative range for this beam
    for (int i = 0; i < extent; ++i) {
      if (f[i] == 0.0f) continue;
      // The inner chords dip to r·cos(phi / 2n) at most.
      const int n_in = t.chords[static_cast<size_t>(i)];
      if (n_in > 0 && t.radius(i) * std::cos(0.5 * t.phi / n_in) > reach) break;
      if (!t.ensure(b, i, &out.region)) continue;
      const double v = f[i];
      auto [it, end] = t.weightsOf(b, i);
      for (; it != end; ++it) {
        const int64_t ix = t.ref_x + it->dx, iy = t.ref_y + it->dy;
        if (ix < out.region.min_x || ix >= out.region.max_x || iy < out.region.min_y || iy >= out.region.max_y) continue;
        accumulator_[static_cast<size_t>((iy - out.region.min_y) * w + (ix - out.region.min_x))] += it->w * v;
      }
    }
  }
  for (size_t k = 0; k < out.values.size(); ++k) out.values[k] = static_cast<float>(accumulator_[k]);
  return OkStatus();
}

Expected<std::vector<PolarOverlap>> ExactOverlayWarp::overlapsOfGridCell(const BeamGeometry& beams,
                                                                         const RadialGeometry& radial,
                                                                         const Pose2& T_world_sensor, double cell_m,
                                                                         int64_t ix, int64_t iy) {
  auto tab = table(beams, radial, T_world_sensor, cell_m);
  if (!tab) return tab.error();
  Table& t = **tab;
  // Distance bounds of the cell from the sensor (local frame).
  const double x0 = static_cast<double>(ix - t.ref_x) * cell_m, y0 = static_cast<double>(iy - t.ref_y) * cell_m;
  const double nx = std::clamp(t.sensor.x, x0, x0 + cell_m) - t.sensor.x;
  const double ny = std::clamp(t.sensor.y, y0, y0 + cell_m) - t.sensor.y;
  const double d_min = std::hypot(nx, ny);
  const double fx = std::max(std::abs(x0 - t.sensor.x), std::abs(x0 + cell_m - t.sensor.x));
  const double fy = std::max(std::abs(y0 - t.sensor.y), std::abs(y0 + cell_m - t.sensor.y));
  const double d_max = std::hypot(fx, fy);
  const int first = std::max(0, static_cast<int>(std::floor((d_min - radial.first_range_m) / radial.cell_m)) - 1);
  std::vector<PolarOverlap> result;
  for (int b = 0; b < beams.beam_count; ++b) {
    for (int i = first; i < radial.cell_count; ++i) {
      const int n_in = t.chords[static_cast<size_t>(i)];
      if (n_in > 0 && t.radius(i) * std::cos(0.5 * t.phi / n_in) > d_max) break;
      t.ensure(b, i, nullptr);
      auto [it, end] = t.weightsOf(b, i);
      for (; it != end; ++it)
        if (t.ref_x + it->dx == ix && t.ref_y + it->dy == iy) result.push_back({b, i, it->w});
    }
  }
  return result;
}

Expected<std::vector<GridOverlap>> ExactOverlayWarp::overlapsOfPolarCell(const BeamGeometry& beams,
                                                                         const RadialGeometry& radial,
                                                                         const Pose2& T_world_sensor, double cell_m,
                                                                         int beam, int radial_cell) {
  auto tab = table(beams, radial, T_world_sensor, cell_m);
  if (!tab) return tab.error();
  if (beam < 0 || beam >= beams.beam_count || radial_cell < 0 || radial_cell >= radial.cell_count)
    return MakeError(ErrorKind::kOutOfRange, "polar cell (" + std::to_string(beam) + ", " +
                                                 std::to_string(radial_cell) + ") is outside the geometry");
  Table& t = **tab;
  t.ensure(beam, radial_cell, nullptr);
  std::vector<GridOverlap> result;
  auto [it, end] = t.weightsOf(beam, radial_cell);
  for (; it != end; ++it) result.push_back({t.ref_x + it->dx, t.ref_y + it->dy, it->w});
  std::sort(result.begin(), result.end(),
            [](const GridOverlap& a, const GridOverlap& b) { return a.iy != b.iy ? a.iy < b.iy : a.ix < b.ix; });
  return result;
}

}  // namespace tessera
