#pragma once
// The options of `tessera bench warp`, shared with `tessera-bench-octomap`, which runs
// the same benchmark with the OctoMap comparator added (so that `tessera` itself links
// no comparator).
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <vector>

#include "bench/WarpComparator.h"

namespace tessera {

// The comparators one run holds against the backends, after opencv-remap.
using WarpComparatorFactory = std::function<std::unique_ptr<WarpComparator>(double cell_m)>;

// Adds the warp benchmark's options to `cmd` and runs it as `cmd`'s callback.
void AddBenchWarpOptions(CLI::App& cmd, std::vector<WarpComparatorFactory> extra_comparators);

}  // namespace tessera
