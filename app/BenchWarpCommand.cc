// `tessera bench warp`: the warp backends against the exact map overlay on real scans
// (bench/WarpBenchmark.h; figures in docs/warp.md). `tessera-bench-octomap` runs the
// same with the OctoMap row (app/BenchOctomapMain.cc).
#include "app/BenchWarpCommand.h"

#include <cstdio>
#include <string>

#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/CommandFailure.h"
#include "app/OptionChecks.h"
#include "bench/JsonReportFile.h"
#include "bench/RemapComparator.h"
#include "bench/WarpBenchmark.h"
#include "bench/WarpReport.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

namespace {

struct BenchWarpCliOptions {
  std::string log;
  std::string backends;
  int scans = 20;
  std::string grid_m = "60x30";
  double cell_m = 0.05;
  std::string cpu_simd = "best";
  int batch = 0;
  GlBatchKernel gl_batch_kernel = GlBatchKernel::kAuto;
  std::string json;
};

constexpr float kClampLogOdds = 7.0f;  // GridFuserOptions' default, as the backends' fusion

void RunBenchWarp(const BenchWarpCliOptions& cli, const std::vector<WarpComparatorFactory>& extra) {
  WarpBenchmarkOptions o;
  o.log_path = cli.log;
  o.scans = cli.scans;
  o.cell_m = cli.cell_m;
  o.batch = cli.batch;
  o.gl_batch_kernel = cli.gl_batch_kernel;
  if (cli.scans < 1) throw CLI::ValidationError("--scans", "must be >= 1");
  if (!(cli.cell_m >= 0.005 && cli.cell_m <= 10.0)) throw CLI::ValidationError("--cell-m", "must be in [0.005, 10] m");
  if (auto s = ParseGridExtent(cli.grid_m, o); !s) throw CLI::ValidationError("--grid-m", s.error().message);
  if (auto s = o.validate(); !s) throw CLI::ValidationError(s.error().message);
  if (auto s = ParseBackendList(cli.backends, o); !s) throw CLI::ValidationError("--backend", s.error().message);
  o.cpu_simd = *cpu::ParseSimdLevel(cli.cpu_simd);  // checked by the option's IsMember
  if (!cpu::SimdLevelSupported(o.cpu_simd))
    throw CLI::ValidationError("--cpu-simd", "this CPU does not run " + cli.cpu_simd);

  std::vector<std::unique_ptr<WarpComparator>> comparators;
  comparators.push_back(std::make_unique<RemapComparator>(kClampLogOdds));
  for (const WarpComparatorFactory& make : extra) comparators.push_back(make(o.cell_m));
  auto result = RunWarpBenchmark(o, std::move(comparators));
  if (!result && result.error().kind == ErrorKind::kInvalidArgument) throw CLI::ValidationError(result.error().message);
  if (!result) FailCommand("tessera bench warp", result.error().message);
  if (result->scans == 0) throw CLI::ValidationError("--log", "no usable scan in " + cli.log);

  const nlohmann::json report = WarpReportJson(o, *result);
  PrintWarpReport(o, cli.grid_m, *result);
  if (auto s = WriteJsonReport(cli.json, report); !s) FailCommand("tessera bench warp", s.error().message);
}

}  // namespace

void AddBenchWarpOptions(CLI::App& cmd, std::vector<WarpComparatorFactory> extra_comparators) {
  auto o = std::make_shared<BenchWarpCliOptions>();
  cmd.add_option("--log", o->log, "CARMEN log (.log or .log.gz)")->required();
  cmd.add_option("--backend", o->backends,
                 "backends, comma-separated (exact,sampling,line,cpu,gl,gl-texture) or 'all'")
      ->type_name("exact|sampling|line|cpu|gl|gl-texture[,...]|all")
      ->required();
  cmd.add_option("--scans", o->scans, "number of scans to replay from the start of the log")
      ->check(FiniteIn(1, 1000000));
  cmd.add_option("--grid-m", o->grid_m, "grid extent WxH, centred on the sensor (m)");
  cmd.add_option("--cell-m", o->cell_m, "cell size (m)")->check(FiniteIn(0.005, 10.0));
  AddChoiceOption(cmd, "--cpu-simd", o->cpu_simd, {"best", "sse2", "avx2", "avx512"},
                  "instruction set of the cpu backend's row kernels (best: the widest this CPU runs)");
  cmd.add_option("--batch", o->batch,
                 "also the cost of one model in batches of N (gl kinds: into the grid kept on the GPU, the changed "
                 "chunks read back; docs/gpu.md); 0: off")
      ->check(FiniteIn(0, 10000));
  AddChoiceOption(cmd, "--gl-batch-kernel", o->gl_batch_kernel,
                  Choices<GlBatchKernel>{{"auto", GlBatchKernel::kAuto},
                                         {"fragment", GlBatchKernel::kFragment},
                                         {"compute", GlBatchKernel::kCompute}},
                  "with --batch, gl: how a batch clamped after every model is drawn: fragment (three draws a "
                  "model), compute (one dispatch a batch, GL 4.3) or auto (compute where the GPU has it)");
  cmd.add_option("--json", o->json, "output JSON file")->required();
  cmd.callback([o, extra = std::move(extra_comparators)] { RunBenchWarp(*o, extra); });
}

void AddBenchWarpCommand(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand(
      "warp",
      "Warp backends against the exact map overlay on real scans (paper 000, Table I); see docs/warp.md. "
      "The OctoMap row: tessera-bench-octomap with the same options");
  AddBenchWarpOptions(*cmd, {});
}

}  // namespace tessera
