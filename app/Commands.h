#pragma once
// Each role of the `tessera` command registers itself on the CLI11 app.
#include <CLI/CLI.hpp>

namespace tessera {

class ShutdownSignal;

void AddDemoCommand(CLI::App& app, ShutdownSignal& shutdown);
void AddLaserCommand(CLI::App& app, ShutdownSignal& shutdown);
void AddFusionCommand(CLI::App& app, ShutdownSignal& shutdown);
void AddGatewayCommand(CLI::App& app, ShutdownSignal& shutdown);

// Monotonic and wall-clock time in nanoseconds.
int64_t NowNs();
int64_t MonotonicNs();

}  // namespace tessera

namespace tessera {
// `tessera bench <what>`: benchmark commands that anyone can rerun.
void AddBenchCommand(CLI::App& app);
void AddBenchWarpCommand(CLI::App& bench);     // app/BenchWarpCommand.cc
void AddBenchWaveletCommand(CLI::App& bench);  // app/BenchWaveletCommand.cc
void AddBenchWireCommand(CLI::App& bench);     // app/BenchWireCommand.cc
void AddBenchFusionCommand(CLI::App& bench);   // app/BenchFusionCommand.cc
void AddBenchTfCommand(CLI::App& bench);       // app/BenchTfCommand.cc
void AddBenchOctreeCommand(CLI::App& bench);   // app/BenchOctreeCommand.cc
void AddDepthCommand(CLI::App& app, ShutdownSignal& shutdown);  // app/DepthCommand.cc
}  // namespace tessera
