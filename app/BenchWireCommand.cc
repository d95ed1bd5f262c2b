// `tessera bench wire`: the size on the wire of sensor model samples, Dirac and
// Gaussian (bench/WireBenchmark.h; figures in docs/benchmarks.md).
#include <cstdio>
#include <memory>

#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "bench/JsonReportFile.h"
#include "bench/WireBenchmark.h"

namespace tessera {

namespace {

struct WireCliOptions {
  WireBenchmarkOptions benchmark;
  std::string json_path;
};

int RunBenchWire(const WireCliOptions& o) {
  auto report = RunWireBenchmark(o.benchmark);
  if (!report) {
    std::fprintf(stderr, "tessera bench wire: %s\n", report.error().ToString().c_str());
    return 2;
  }
  std::printf("%s\n", report->dump(2).c_str());
  if (!o.json_path.empty()) {
    if (auto s = WriteJsonReport(o.json_path, *report); !s) {
      std::fprintf(stderr, "tessera bench wire: cannot write %s\n", o.json_path.c_str());
      return 2;
    }
  }
  return 0;
}

}  // namespace

void AddBenchWireCommand(CLI::App& bench) {
  auto o = std::make_shared<WireCliOptions>();
  CLI::App* cmd = bench.add_subcommand("wire", "Size on the wire of sensor model samples (Dirac and Gaussian)");
  cmd->add_option("--log", o->benchmark.log_path, "CARMEN log with the scans")->required()->check(CLI::ExistingFile);
  cmd->add_option("--scans", o->benchmark.scans, "number of scans")->check(FiniteIn(1, 100000));
  // The sensor models' radial cell sizes (DiracModelOptions, TelemetricModelOptions).
  cmd->add_option("--cell-m", o->benchmark.cell_m, "radial cell size (m)")->check(FiniteIn(0.001, 10.0));
  cmd->add_option("--json", o->json_path, "write the result here too (default: stdout only)");
  cmd->callback([o] {
    if (const int rc = RunBenchWire(*o); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace tessera
