// `tessera-bench-octomap`: `tessera bench warp` with the OctoMap comparator row added
// (bench/OctomapComparator.h), with the same options and the same report. A program of
// its own so that the product binary `tessera` does not link OctoMap.
#include <CLI/CLI.hpp>

#include "app/BenchWarpCommand.h"
#include "app/CliHelp.h"
#include "bench/OctomapComparator.h"

int main(int argc, char** argv) {
  CLI::App app{
      "tessera bench warp with the OctoMap comparator: warp backends, opencv-remap and OctoMap against the exact "
      "map overlay on real scans (paper 000, Table I); see docs/warp.md"};
  tessera::ShowDefaults(app);
  tessera::AddBenchWarpOptions(app, {[](double cell_m) { return tessera::MakeOctomapComparator(cell_m); }});
  CLI11_PARSE(app, argc, argv);
  return 0;
}
