#include "wavelet/WaveletRasterizer.h"

#include <algorithm>
#include <cmath>

#include "wavelet/PolarFootprint.h"
#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletUpdater.h"

namespace tessera {

Status RasterOptions::validate() const {
  if (!std::isfinite(clamp_log_odds) || !(clamp_log_odds > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  return OkStatus();
}

namespace {

using wavelet_detail::Action;
using wavelet_detail::KeepOrSnap;
using wavelet_detail::SnapToClamp;

// The update policy of rasterize(): blocks of cell centres classified by the footprint,
// cells evaluated by point sampling.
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
                 wavelet_detail::kAtClampRelTolerance * options.clamp_log_odds, local};
  WaveletUpdater<RasterPolicy>{*this, p}.run();
  if (stats != nullptr) *stats = local;
  return OkStatus();
}

}  // namespace tessera
