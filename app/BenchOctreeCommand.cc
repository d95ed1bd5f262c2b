// `tessera bench octree`: TUM RGB-D depth frames into the wavelet octree, per-frame time
// and memory against a dense grid (bench/OctreeBenchmark.h). `tessera-bench-octomap
// octree` runs it with the same options and the OctoMap comparator.
#include "app/BenchOctreeCommand.h"

#include <cstdio>
#include <memory>
#include <string>
#include <utility>

#include "app/CliHelp.h"
#include "app/CommandFailure.h"
#include "app/Commands.h"
#include "app/OptionChecks.h"
#include "bench/JsonReportFile.h"
#include "bench/OctreeBenchmark.h"

namespace tessera {

namespace {

struct BenchOctreeCliOptions {
  OctreeBenchmarkOptions benchmark;
  std::string model = "half-gaussian";
  std::string json;
};

void RunBenchOctree(BenchOctreeCliOptions& cli, const std::string& program,
                    const std::vector<OctreeComparatorFactory>& comparators) {
  auto kind = ParseKinectModelKind(cli.model);
  if (!kind) throw CLI::ValidationError(kind.error().message);
  cli.benchmark.insert.kind = *kind;
  auto report = RunOctreeBenchmark(cli.benchmark, comparators);
  if (!report && report.error().kind == ErrorKind::kInvalidArgument) throw CLI::ValidationError(report.error().message);
  if (!report) FailCommand(program, report.error().message);
  std::printf("%s\n", report->dump(2).c_str());
  if (auto s = WriteJsonReport(cli.json, *report); !s) FailCommand(program, s.error().message);
}

}  // namespace

void AddBenchOctreeOptions(CLI::App& command, std::string program, std::vector<OctreeComparatorFactory> comparators) {
  auto o = std::make_shared<BenchOctreeCliOptions>();
  CLI::App* cmd = &command;
  cmd->add_option("--tum", o->benchmark.tum_dir, "TUM RGB-D folder (associations.txt, camera.yaml, depth/)")
      ->required();
  cmd->add_option("--cell-m", o->benchmark.cell_m, "voxel edge (m) (default: 0.05)")->check(FiniteIn(0.005, 1.0));
  cmd->add_option("--json", o->json, "output JSON file")->required();
  cmd->add_option("--max-frames", o->benchmark.max_frames,
                  "the first frames of associations.txt; 0: all (default: 30)")
      ->check(FiniteIn(0, 1000000));
  cmd->add_option("--dense-frames", o->benchmark.dense_frames,
                  "frames fused into the dense reference that max_abs_diff compares with, after that many frames "
                  "(default: 30)")
      ->check(FiniteIn(0, 1000000));
  cmd->add_option("--pixel-stride", o->benchmark.insert.pixel_stride,
                  "every n-th pixel in u and v becomes a ray (default: 1)")
      ->check(FiniteIn(1, 64));
  cmd->add_option("--max-range-m", o->benchmark.insert.max_range_m,
                  "no-return range along the ray (m): longer rays are dropped (default: 6)")
      ->check(FiniteIn(0.5, 100.0, IntervalEnds::kOpenLow));
  cmd->add_option("--p-occ", o->benchmark.insert.p_occ, "p(m | z) at the hit (default: 0.7)")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--p-free", o->benchmark.insert.p_free,
                  "p(m | z) between the camera and the hit; prior 0.5 (default: 0.4)")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--max-free-block-level", o->benchmark.insert.max_free_block_level,
                  "wholly free blocks up to 2^level voxels a side go in one addBlock; 0: every voxel in the batch "
                  "(default: 0)")
      ->check(FiniteIn(0, 8));
  cmd->add_option("--threads", o->benchmark.insert.threads,
                  "threads tracing each frame's rays, each with a scratch box of its own (default: 1)")
      ->check(FiniteIn(1, 64));
  AddChoiceOption(*cmd, "--model", o->model, {"ideal", "gaussian", "half-gaussian"},
                  "the 1D model along each ray (components/KinectModel.h) (default: half-gaussian)");
  cmd->callback([o, program = std::move(program), comparators = std::move(comparators)] {
    RunBenchOctree(*o, program, comparators);
  });
}

void AddBenchOctreeCommand(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand(
      "octree",
      "TUM RGB-D depth frames into the 3D wavelet octree: time per frame, memory against a dense grid. "
      "The OctoMap row: tessera-bench-octomap octree with the same options");
  AddBenchOctreeOptions(*cmd, "tessera bench octree", {});
}

}  // namespace tessera
