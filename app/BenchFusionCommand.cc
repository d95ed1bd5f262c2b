// `tessera bench fusion`: N simulated sensors publish through DDS to a real
// `tessera fusion` process, a child of this one (bench/FusionBenchmark.h; figures in
// docs/benchmarks.md).
#include <cstdio>
#include <memory>

#include "app/ChildProcess.h"
#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "app/DdsCli.h"
#include "bench/FusionBenchmark.h"
#include "bench/FusionReport.h"
#include "bench/JsonReportFile.h"

namespace tessera {

namespace {

// The latency a model should stay within from the sensor's write to the grid: the
// fusion service's p99 target (docs/fusion.md).
constexpr double kSlowModelMs = 50.0;

// `tessera fusion` as a child: this same executable (ChildProcess runs /proc/self/exe).
class FusionChild final : public FusionProcess {
 public:
  explicit FusionChild(ChildProcess child) : child_(std::move(child)) {}
  pid_t pid() const override { return child_.pid(); }
  bool poll() override { return child_.poll(); }
  int exitStatus() const override { return child_.exitStatus(); }
  int stop(double grace_s) override { return child_.stop(grace_s); }

 private:
  ChildProcess child_;
};

Expected<std::unique_ptr<FusionProcess>> SpawnFusion(const std::vector<std::string>& argv) {
  auto child = ChildProcess::Spawn("fusion", argv, ChildStdout::kInherit);
  if (!child) return child.error();
  return std::unique_ptr<FusionProcess>(std::make_unique<FusionChild>(std::move(*child)));
}

void RunBenchFusion(const FusionBenchmarkOptions& o, const std::string& json_path, const CLI::Option& gl_grid) {
  const char* role = "bench fusion";
  if (o.gl_filter != "box" && o.backend != "gl")
    throw CLI::ValidationError("--gl-filter", "texture needs --backend gl (it is the gl backend's filter)");
  if (gl_grid.count() > 0 && o.backend != "gl")
    throw CLI::ValidationError("--gl-grid", "needs --backend gl (it says where the gl backend keeps the grid)");
  std::fprintf(stderr,
               "tessera bench fusion: %d vehicles x %d sensors x %.1f Hz for %.0f s, backend %s, %d fusion shards, "
               "domain %d\n",
               o.vehicles, o.sensors, o.rate_hz, o.duration_s, o.backend.c_str(), o.shards, o.resolvedDomain());
  auto result = RunFusionBenchmark(o, SpawnFusion);
  if (!result) Fail(role, result.error());
  PrintFusionDiagnostics(*result, kSlowModelMs);
  const nlohmann::ordered_json report = FusionReportJson(*result);
  if (!json_path.empty()) (void)WriteJsonReport(json_path, report);
  std::printf("%s\n", report.dump().c_str());
}

}  // namespace

void AddBenchFusionCommand(CLI::App& bench) {
  auto o = std::make_shared<FusionBenchmarkOptions>();
  auto json_path = std::make_shared<std::string>();
  CLI::App* cmd = bench.add_subcommand("fusion", "N simulated sensors through DDS into a real fusion process");
  cmd->add_option("--sensors", o->sensors, "number of simulated sensors (DataWriters) per vehicle")
      ->check(FiniteIn(1, 1000));
  cmd->add_option("--vehicles", o->vehicles,
                  "simulated vehicles, each with --sensors sensors, in car parks 300 m apart on a square grid "
                  "(default: 1)")
      ->check(FiniteIn(1, 1000));
  cmd->add_option("--shards", o->shards,
                  "fusion processes, tessera fusion --shard I/N for I in 0..N-1 (default: 1, one unsharded fusion)")
      ->check(FiniteIn(1, 16));
  AddChoiceOption(*cmd, "--shard-delivery", o->shard_delivery, {"filtered", "every"},
                  "with --shards: the shards' --shard-delivery (filtered: only the models that can touch a shard "
                  "reach it; every: each shard takes every model)");
  cmd->add_option("--rate", o->rate_hz, "scans per second per sensor (Hz)")->check(FiniteIn(0.1, 1000.0));
  cmd->add_option("--duration", o->duration_s, "time of publishing (s)")->check(FiniteIn(1.0, 3600.0));
  AddChoiceOption(*cmd, "--backend", o->backend, {"exact", "sampling", "line", "cpu", "gl"},
                  "fusion's warp backend (tessera fusion --backend); the default is tessera fusion's own");
  AddChoiceOption(*cmd, "--gl-filter", o->gl_filter, {"box", "texture"},
                  "with --backend gl: fusion's filter (tessera fusion --gl-filter)");
  CLI::Option* gl_grid = AddChoiceOption(*cmd, "--gl-grid", o->gl_grid, {"gpu", "host"},
                  "with --backend gl: where fusion keeps the grid (tessera fusion --gl-grid)");
  AddChoiceOption(*cmd, "--overflow", o->overflow, {"auto", "newest-wins", "back-pressure"},
                  "fusion's overflow policy (tessera fusion --overflow)");
  cmd->add_option("--prefault-mb", o->prefault_mb,
                  "fusion's heap prefault, tessera fusion --prefault-mb (MB) (default: fusion's own)")
      ->check(FiniteIn(0, 1024));
  cmd->add_option("--max-batch", o->max_batch,
                  "models fusion takes per drain, tessera fusion --max-batch (default: fusion's own)")
      ->check(FiniteIn(1, 64));
  cmd->add_option("--lanes", o->lanes, "samples fusion warps at once (tessera fusion --lanes; 0: its default)")
      ->check(FiniteIn(0, 64));
  AddChoiceOption(*cmd, "--cpu-simd", o->cpu_simd, {"best", "sse2", "avx2", "avx512"},
                  "fusion's cpu row kernels (tessera fusion --cpu-simd)");
  cmd->add_option("--domain", o->domain_id, "DDS domain (0: 200 + pid % 30, apart from demos and tests)")
      ->check(FiniteIn(0, 232));
  cmd->add_option("--json", *json_path, "write the result here too (default: stdout only)");
  cmd->callback([o, json_path, gl_grid] { RunBenchFusion(*o, *json_path, *gl_grid); });
}

}  // namespace tessera
