#include "app/Commands.h"

namespace tessera {

void AddBenchCommand(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks that write JSON results (see docs/benchmarks.md)");
  bench->require_subcommand(1);
  AddBenchWarpCommand(*bench);
  AddBenchWaveletCommand(*bench);
  AddBenchWireCommand(*bench);
  AddBenchFusionCommand(*bench);
  AddBenchTfCommand(*bench);
  AddBenchOctreeCommand(*bench);
}

}  // namespace tessera
