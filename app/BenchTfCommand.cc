// `tessera bench tf`: the cost of one transform lookup in a tree of 100 frames
// (bench/TfBenchmark.h; figures in docs/tf.md).
#include <cstdio>
#include <memory>
#include <string>

#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "bench/JsonReportFile.h"
#include "bench/TfBenchmark.h"

namespace tessera {

namespace {

struct TfCliOptions {
  TfBenchmarkOptions benchmark;
  std::string json_path;
};

int RunBenchTf(const TfCliOptions& o) {
  auto report = RunTfBenchmark(o.benchmark);
  if (!report) {
    std::fprintf(stderr, "tessera bench tf: %s\n", report.error().ToString().c_str());
    return 2;
  }
  std::printf("%s\n", report->dump(2).c_str());
  if (!o.json_path.empty()) {
    if (auto s = WriteJsonReport(o.json_path, *report); !s) {
      std::fprintf(stderr, "tessera bench tf: cannot write %s: %s\n", o.json_path.c_str(), s.error().message.c_str());
      return 2;
    }
  }
  return 0;
}

}  // namespace

void AddBenchTfCommand(CLI::App& bench) {
  auto o = std::make_shared<TfCliOptions>();
  CLI::App* cmd = bench.add_subcommand("tf", "Cost of one transform lookup in a tree of 100 frames (docs/tf.md)");
  cmd->add_option("--lookups", o->benchmark.lookups, "lookups of each kind (per scan, any two frames)")
      ->check(FiniteIn(1, 10000000));
  cmd->add_option("--json", o->json_path, "write the result here too (default: stdout only)");
  cmd->callback([o] {
    if (const int rc = RunBenchTf(*o); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace tessera
