#include "components/KinectModel.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/Check.h"

namespace tessera {

namespace {
// Beyond this many σ the Gaussian weight is cut to exactly 0 (see the header).
constexpr double kCutoffSigmas = 4.0;
}  // namespace

double KinectDepthSigma(double depth_m) {
  TESSERA_CHECK(std::isfinite(depth_m) && depth_m >= 0.0);
  const auto& t = kKinectSigmaTable;
  if (depth_m <= t.front().depth_m) return t.front().sigma_m;
  size_t hi = 1;
  while (hi + 1 < t.size() && depth_m > t[hi].depth_m) ++hi;
  // Inside the table: the segment holding z; beyond it: the last segment, extended.
  const KinectSigmaRow& a = t[hi - 1];
  const KinectSigmaRow& b = t[hi];
  return a.sigma_m + (depth_m - a.depth_m) * (b.sigma_m - a.sigma_m) / (b.depth_m - a.depth_m);
}

TelemetricModelOptions KinectTelemetricModelOptions(double max_range_m, double cell_m) {
  TelemetricModelOptions o;
  o.elementary = ElementaryModel::kGaussian;
  o.cell_m = cell_m;
  o.cells = static_cast<int>(std::ceil(max_range_m / cell_m - 1e-9));
  for (const KinectSigmaRow& row : kKinectSigmaTable) o.sigma_table_m.emplace_back(row.depth_m, row.sigma_m);
  if (max_range_m > kKinectSigmaTable.back().depth_m)
    o.sigma_table_m.emplace_back(max_range_m, KinectDepthSigma(max_range_m));
  o.sigma_m = kKinectSigmaTable.front().sigma_m;  // unused with a table; kept valid
  return o;
}

const char* ToString(KinectModelKind kind) {
  switch (kind) {
    case KinectModelKind::kIdeal: return "ideal";
    case KinectModelKind::kGaussian: return "gaussian";
    case KinectModelKind::kHalfGaussian: return "half-gaussian";
  }
  return "?";
}

Expected<KinectModelKind> ParseKinectModelKind(std::string_view name) {
  if (name == "ideal") return KinectModelKind::kIdeal;
  if (name == "gaussian") return KinectModelKind::kGaussian;
  if (name == "half-gaussian") return KinectModelKind::kHalfGaussian;
  return MakeError(ErrorKind::kInvalidArgument,
                   "unknown Kinect model '" + std::string(name) + "' (ideal, gaussian, half-gaussian)");
}

const char* ToString(OverlapRule rule) {
  switch (rule) {
    case OverlapRule::kNone: return "none";
    case OverlapRule::kProtectHitCells: return "protect-hits";
  }
  return "?";
}

Expected<OverlapRule> ParseOverlapRule(std::string_view name) {
  if (name == "none") return OverlapRule::kNone;
  if (name == "protect-hits") return OverlapRule::kProtectHitCells;
  return MakeError(ErrorKind::kInvalidArgument, "unknown overlap rule '" + std::string(name) + "' (none, protect-hits)");
}

Status KinectModelOptions::validate() const {
  if (kind != KinectModelKind::kIdeal && kind != KinectModelKind::kGaussian && kind != KinectModelKind::kHalfGaussian)
    return MakeError(ErrorKind::kInvalidArgument, "unknown Kinect model kind");
  if (!(p_free > 0.0 && p_free < prior && prior < p_occ && p_occ < 1.0))
    return MakeError(ErrorKind::kInvalidArgument,
                     "Kinect model levels need 0 < p_free < prior < p_occ < 1, got p_free " + std::to_string(p_free) +
                         ", prior " + std::to_string(prior) + ", p_occ " + std::to_string(p_occ));
  if (!(range_cell_m >= 1e-3 && range_cell_m <= 10.0))
    return MakeError(ErrorKind::kInvalidArgument, "range_cell_m must be in [0.001, 10] m");
  if (no_return != NoReturnPolicy::kDiscard && no_return != NoReturnPolicy::kNoImpact)
    return MakeError(ErrorKind::kInvalidArgument, "unknown no-return policy");
  if (overlap != OverlapRule::kNone && overlap != OverlapRule::kProtectHitCells)
    return MakeError(ErrorKind::kInvalidArgument, "unknown overlap rule");
  if (!(grid_cell_m >= 1e-3 && grid_cell_m <= 10.0))
    return MakeError(ErrorKind::kInvalidArgument, "grid_cell_m must be in [0.001, 10] m");
  return OkStatus();
}

double LogOddsRelativeToPrior(double p, double prior) {
  return std::log(p / (1.0 - p)) - std::log(prior / (1.0 - prior));
}

void FillKinectBeam(double range_m, double sigma_m, const KinectModelOptions& o, std::span<float> cells) {
  TESSERA_CHECK(std::isfinite(range_m) && range_m >= 0.0 && !cells.empty());
  const int n = static_cast<int>(cells.size());
  const double c = o.range_cell_m;
  const float l_free = static_cast<float>(LogOddsRelativeToPrior(o.p_free, o.prior));
  const float l_occ = static_cast<float>(LogOddsRelativeToPrior(o.p_occ, o.prior));
  // Cell i covers ]i c, (i+1) c]; a reading of exactly 0 falls in cell 0 (as BuildDiracModel).
  const int hit = std::clamp(static_cast<int>(std::ceil(range_m / c)) - 1, 0, n - 1);
  std::fill(cells.begin(), cells.begin() + hit, l_free);
  cells[static_cast<size_t>(hit)] = l_occ;
  std::fill(cells.begin() + hit + 1, cells.end(), 0.0f);
  if (o.kind == KinectModelKind::kIdeal) return;
  TESSERA_CHECK(std::isfinite(sigma_m) && sigma_m > 0.0);

  const double reach = kCutoffSigmas * sigma_m;
  const double inv_two_var = 1.0 / (2.0 * sigma_m * sigma_m);
  auto weight = [&](int i) {
    const double d = std::max({0.0, i * c - range_m, range_m - (i + 1) * c});
    return d > reach ? 0.0 : std::exp(-d * d * inv_two_var);
  };
  // Before the hit: free rising toward occupied within reach.
  const int lo = std::max(0, static_cast<int>(std::floor((range_m - reach) / c)) - 1);
  for (int i = lo; i < hit; ++i) {
    const double w = weight(i);
    if (w > 0.0) cells[static_cast<size_t>(i)] = static_cast<float>(LogOddsRelativeToPrior(o.p_free + (o.p_occ - o.p_free) * w, o.prior));
  }
  if (o.kind == KinectModelKind::kHalfGaussian) return;
  // Behind the hit (kGaussian): occupied decaying to the prior (0).
  const int hi = std::min(n - 1, static_cast<int>(std::ceil((range_m + reach) / c)) + 1);
  for (int i = hit + 1; i <= hi; ++i) {
    const double w = weight(i);
    if (w > 0.0) cells[static_cast<size_t>(i)] = static_cast<float>(LogOddsRelativeToPrior(o.prior + (o.p_occ - o.prior) * w, o.prior));
  }
}

namespace {

CellIndex WorldCellOf(const Eigen::Vector2d& p, double grid_cell_m) {
  return {static_cast<int64_t>(std::floor(p.x() / grid_cell_m)), static_cast<int64_t>(std::floor(p.y() / grid_cell_m))};
}

bool IsHit(float r, const LaserScan& scan) { return std::isfinite(r) && r >= scan.min_range_m && r < scan.max_range_m && r >= 0.0f; }

}  // namespace

std::vector<CellIndex> ScanHitCells(const LaserScan& scan, double grid_cell_m) {
  TESSERA_CHECK(grid_cell_m > 0.0 && static_cast<int>(scan.ranges_m.size()) == scan.geometry.beam_count);
  const Pose2 T_world_sensor = scan.T_world_vehicle * scan.T_vehicle_sensor;
  std::vector<CellIndex> cells;
  cells.reserve(scan.ranges_m.size());
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const float r = scan.ranges_m[static_cast<size_t>(b)];
    if (!IsHit(r, scan)) continue;
    const double a = scan.geometry.angleOf(b);
    cells.push_back(WorldCellOf(T_world_sensor * Eigen::Vector2d(r * std::cos(a), r * std::sin(a)), grid_cell_m));
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  return cells;
}

int64_t ApplyOverlappingCellRule(std::span<const CellIndex> hit_cells, float occupied_log_odds, const CellBounds& region,
                                 std::span<float> values) {
  const int64_t w = region.empty() ? 0 : region.max_x - region.min_x;
  const int64_t h = region.empty() ? 0 : region.max_y - region.min_y;
  TESSERA_CHECK(static_cast<int64_t>(values.size()) == w * h);
  int64_t raised = 0;
  for (const CellIndex& c : hit_cells) {
    if (c.ix < region.min_x || c.ix >= region.max_x || c.iy < region.min_y || c.iy >= region.max_y) continue;
    float& v = values[static_cast<size_t>((c.iy - region.min_y) * w + (c.ix - region.min_x))];
    if (v < occupied_log_odds) {
      v = occupied_log_odds;
      ++raised;
    }
  }
  return raised;
}

Expected<PolarModel> BuildKinectModel(const LaserScan& scan, const KinectModelOptions& options, KinectModelStats* stats) {
  if (auto s = options.validate(); !s) return s.error();
  if (auto s = scan.geometry.validate(); !s) return s.error();
  if (static_cast<int>(scan.ranges_m.size()) != scan.geometry.beam_count)
    return MakeError(ErrorKind::kInconsistent, "scan has " + std::to_string(scan.ranges_m.size()) +
                                                   " ranges but its geometry declares " +
                                                   std::to_string(scan.geometry.beam_count) + " beams");
  if (!(std::isfinite(scan.max_range_m) && scan.max_range_m > 0.0 && scan.max_range_m < 1e4))
    return MakeError(ErrorKind::kInvalidArgument, "max_range_m must be finite and in ]0, 10 km[");
  if (!(std::isfinite(scan.min_range_m) && scan.min_range_m >= 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "min_range_m must be finite and >= 0");
  if (!scan.T_world_vehicle.isFinite() || !scan.T_vehicle_sensor.isFinite())
    return MakeError(ErrorKind::kInvalidArgument, "scan poses must be finite");
  RadialGeometry radial;
  radial.first_range_m = 0.0;
  radial.cell_m = options.range_cell_m;
  radial.cell_count = static_cast<int>(std::ceil(scan.max_range_m / options.range_cell_m - 1e-9));
  if (auto s = ValidateModelSize(scan.geometry, radial); !s) return s.error();
  const int n = radial.cell_count;
  PolarModel model(scan.geometry, radial);
  KinectModelStats local;
  const float l_free = static_cast<float>(LogOddsRelativeToPrior(options.p_free, options.prior));
  for (int b = 0; b < scan.geometry.beam_count; ++b) {
    const float r = scan.ranges_m[static_cast<size_t>(b)];
    const std::span<float> cells(model.beam(b), static_cast<size_t>(n));
    if (std::isnan(r) || r < 0.0f || r < scan.min_range_m) {
      ++local.beams.beams_invalid;
      continue;
    }
    if (r >= scan.max_range_m) {
      ++local.beams.beams_no_return;
      if (options.no_return == NoReturnPolicy::kNoImpact) std::fill(cells.begin(), cells.end(), l_free);
      continue;
    }
    ++local.beams.beams_hit;
    const double cos_a = std::cos(scan.geometry.angleOf(b));
    // Beams beyond ±90° have no depth along the axis; their ray noise is taken as the range's own.
    const double sigma = cos_a > 1e-3 ? KinectDepthSigma(r * cos_a) / cos_a : KinectDepthSigma(r);
    FillKinectBeam(r, sigma, options, cells);
  }

  if (options.overlap == OverlapRule::kProtectHitCells) {
    const std::vector<CellIndex> hits = ScanHitCells(scan, options.grid_cell_m);
    const Pose2 T_world_sensor = scan.T_world_vehicle * scan.T_vehicle_sensor;
    for (int b = 0; b < scan.geometry.beam_count && !hits.empty(); ++b) {
      const double a = scan.geometry.angleOf(b);
      const Eigen::Vector2d dir(std::cos(a), std::sin(a));
      float* v = model.beam(b);
      for (int i = 0; i < n; ++i) {
        if (!(v[i] < 0.0f)) continue;
        const CellIndex c = WorldCellOf(T_world_sensor * (((i + 0.5) * options.range_cell_m) * dir), options.grid_cell_m);
        if (std::binary_search(hits.begin(), hits.end(), c)) {
          v[i] = 0.0f;
          ++local.cells_protected;
        }
      }
    }
  }
  if (stats != nullptr) *stats = local;
  return model;
}

}  // namespace tessera
