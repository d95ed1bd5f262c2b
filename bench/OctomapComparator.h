#pragma once
// The OctoMap comparator of `bench warp`, in a library of its own so that only
// `tessera-bench-octomap` links OctoMap. An OcTree at the grid's cell size; the hit
// points of the scan (no-return beams skipped, rays not clipped to the grid) at
// z = cell/2, origin at z = cell/2; prob_hit/prob_miss from the scan's median Dirac
// values at and before the hit; clamping thresholds at 0 and 1 (log-odds +-inf, so it
// never clamps). Timed: insertPointCloud into one persistent tree (OctoMap's own
// fusion). Update: a fresh tree per scan, read back at the voxel layer z in [0, cell).
#include <memory>

#include "bench/WarpComparator.h"

namespace tessera {

std::unique_ptr<WarpComparator> MakeOctomapComparator(double cell_m);

}  // namespace tessera
