// `tessera-bench-octomap`: `tessera bench warp` with the OctoMap comparator row added
// (bench/OctomapComparator.h), and `tessera-bench-octomap octree`: `tessera bench octree`
// with the OctoMap comparator (bench/OctomapOctreeComparator.h); each with the same
// options and the same report. A program of its own so that the product binary `tessera`
// does not link OctoMap. The warp form keeps its options at the top level, as it had them
// before the octree form came; "octree" as the first word picks the other.
#include <CLI/CLI.hpp>
#include <string_view>

#include "app/BenchOctreeCommand.h"
#include "app/BenchWarpCommand.h"
#include "app/CliHelp.h"
#include "bench/OctomapComparator.h"
#include "bench/OctomapOctreeComparator.h"

int main(int argc, char** argv) {
  if (argc > 1 && std::string_view(argv[1]) == "octree") {
    CLI::App app{
        "tessera bench octree with the OctoMap comparator: TUM RGB-D depth frames into the 3D wavelet octree and, "
        "as the same points, into OctoMap's insertPointCloud; per-frame time, memory and the voxels' agreement",
        "tessera-bench-octomap octree"};
    tessera::ShowDefaults(app);
    tessera::AddBenchOctreeOptions(app, "tessera-bench-octomap octree",
                                   {[] { return tessera::MakeOctomapOctreeComparator(); }});
    CLI11_PARSE(app, argc - 1, argv + 1);
    return 0;
  }
  CLI::App app{
      "tessera bench warp with the OctoMap comparator: warp backends, opencv-remap and OctoMap against the exact "
      "map overlay on real scans (paper 000, Table I); see docs/warp.md. "
      "tessera-bench-octomap octree --help: tessera bench octree with the OctoMap comparator"};
  tessera::ShowDefaults(app);
  tessera::AddBenchWarpOptions(app, {[](double cell_m) { return tessera::MakeOctomapComparator(cell_m); }});
  CLI11_PARSE(app, argc, argv);
  return 0;
}
