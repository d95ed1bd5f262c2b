#pragma once
// The whole `tessera` command line: every subcommand and its options on one CLI11
// app. main() parses with it; tests/app/CliHelpTest.cc walks the same app's options.
#include <CLI/CLI.hpp>

namespace tessera {

class ShutdownSignal;

// Adds every subcommand to `app` (which must have none yet).
void AddTesseraCommands(CLI::App& app, ShutdownSignal& shutdown);

}  // namespace tessera
