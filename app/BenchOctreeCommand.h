#pragma once
// The options of `tessera bench octree`, shared with `tessera-bench-octomap octree`, which
// runs the same benchmark with the OctoMap comparator added (so that `tessera` itself
// links no comparator).
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "bench/OctreeComparator.h"

namespace tessera {

// Adds the octree benchmark's options to `cmd` and runs it as `cmd`'s callback, with
// `comparators` after the inserter; `program` names the command in its errors.
void AddBenchOctreeOptions(CLI::App& cmd, std::string program, std::vector<OctreeComparatorFactory> comparators);

}  // namespace tessera
