// `tessera bench wavelet`: the memory of the wavelet world map against a dense grid
// over a whole log (bench/WaveletBenchmark.h; figures in docs/wavelet.md).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/CommandFailure.h"
#include "app/OptionChecks.h"
#include "bench/JsonReportFile.h"
#include "bench/WaveletBenchmark.h"
#include "bench/WaveletReport.h"

namespace tessera {

namespace {

struct BenchWaveletCliOptions {
  std::string log;
  double cell_m = 0.05;
  std::string json;
  std::string method = "lazy";
  std::vector<float> compress;
  double replay_hz = 0.0;
  std::string model = "dirac";
  bool compare_algorithms = false;
};

void RunBenchWavelet(const BenchWaveletCliOptions& cli) {
  WaveletBenchmarkOptions o;
  o.log_path = cli.log;
  o.cell_m = cli.cell_m;
  o.method = cli.method == "lazy"         ? WaveletInsertMethod::kLazy
             : cli.method == "exhaustive" ? WaveletInsertMethod::kExhaustive
             : cli.method == "patch"      ? WaveletInsertMethod::kPatch
             : cli.method == "fuse"       ? WaveletInsertMethod::kFuse
                                          : WaveletInsertMethod::kLive;
  o.model = cli.model == "paper" ? WaveletScanModel::kPaperConstant : WaveletScanModel::kDirac;
  o.compare_algorithms = cli.compare_algorithms;
  o.compress_thresholds = cli.compress;
  o.live_replay_hz = cli.replay_hz;
  auto result = RunWaveletBenchmark(o);
  if (!result && result.error().kind == ErrorKind::kInvalidArgument) throw CLI::ValidationError(result.error().message);
  if (!result) FailCommand("tessera bench wavelet", result.error().message);
  const nlohmann::json report = WaveletReportJson(o, *result);
  PrintWaveletReport(o, cli.method, *result);
  if (auto s = WriteJsonReport(cli.json, report); !s) FailCommand("tessera bench wavelet", s.error().message);
}

}  // namespace

void AddBenchWaveletCommand(CLI::App& bench) {
  auto o = std::make_shared<BenchWaveletCliOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "wavelet", "Memory of the wavelet world map against a dense grid over a whole log (paper 001); docs/wavelet.md");
  cmd->add_option("--log", o->log, "CARMEN log (.log or .log.gz)")->required();
  // The wavelet map's cell sizes (WaveletMapOptions).
  cmd->add_option("--cell-m", o->cell_m, "cell size (m)")->check(FiniteIn(1e-4, 1e3));
  cmd->add_option("--json", o->json, "output JSON file")->required();
  AddChoiceOption(*cmd, "--method", o->method, {"lazy", "exhaustive", "patch", "fuse", "live"},
                  "how scans enter the wavelet map: lazy (hierarchical rasterization, Algorithm 2), exhaustive "
                  "(Algorithm 1, linear: compared with the unclamped dense sum), patch (addPatch of clamped_new - old "
                  "from the dense reference), fuse (fusePatch of the update) or live (the laser model, fusion's "
                  "service and the gateway's map feed, as a running system builds its map)");
  AddChoiceOption(*cmd, "--model", o->model, {"dirac", "paper"},
                  "scan model of every method but live: dirac (BuildDiracModel's defaults) or paper (the same beams "
                  "with paper 001's constant log-odds, -5.46 before the hit and 16.97 at it)");
  cmd->add_flag("--compare-algorithms", o->compare_algorithms,
                "lazy, exhaustive: also rasterize every scan with the other algorithm into a second map and report "
                "both medians (algorithm1_ms_median, algorithm2_ms_median, algorithm2_speedup) (default: off)");
  cmd->add_option("--replay-hz", o->replay_hz,
                  "live: scans per second of fusion's clock (Hz), as a fast replay feeds it; 0: the log's stamps, the "
                  "recorded pace")
      ->check(FiniteIn(0.0, 1e6));
  cmd->add_option("--compress", o->compress,
                  "also report lossy compress(T) of the final map for these thresholds (log-odds), comma-separated "
                  "(default: none)")
      ->delimiter(',')
      ->default_str("")
      ->check(FiniteIn(0.0, 1e6));
  cmd->callback([o] { RunBenchWavelet(*o); });
}

}  // namespace tessera
