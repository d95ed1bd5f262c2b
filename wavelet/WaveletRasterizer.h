#pragma once
// Hierarchical rasterization of a polar model straight into the wavelet map (paper 001,
// Algorithms 1 and 2): WaveletMap::rasterize's options and statistics. The model is read
// through a PolarFootprint (wavelet/PolarFootprint.h); the tree walk is the map's update
// recursion (wavelet/WaveletUpdater.h), with a policy that classifies each block of cell
// centres and evaluates cells only where a block cannot be decided as a whole.
#include <cstdint>

#include "core/Expected.h"

namespace tessera {

enum class RasterAlgorithm {
  // Algorithm 1 (exhaustive): linear, no clamp. A block wholly in one uniform run gets
  // its scaling coefficient shifted (finer details unchanged); a block the field of view
  // misses is skipped; anything else is refined down to the cells.
  kExhaustive,
  // Algorithm 2 (lazy), with the clamp: new = clamp(old + update) per cell. Stops where a
  // block is uniform and already at the clamp bound the update pushes towards (so
  // repeated empty updates of known-empty space do not refine), updates a uniform block
  // wholly in one uniform run as a whole, and refines the rest (the clamp makes the
  // update of a non-uniform block non-uniform).
  kLazy,
};

struct RasterOptions {
  RasterAlgorithm algorithm = RasterAlgorithm::kLazy;
  float clamp_log_odds = 7.0f;  // kLazy only; > 0
  Status validate() const;
};

struct RasterStats {
  int64_t blocks_visited = 0;   // blocks classified
  int64_t cells_evaluated = 0;  // finest-level point samples
  int64_t uniform_updates = 0;  // blocks updated as a whole
  int64_t lazy_stops = 0;       // uniform blocks left alone because already at the clamp
};

}  // namespace tessera
