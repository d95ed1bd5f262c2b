#pragma once
// `tessera model`: prints the general telemetric sensor model (docs/models.md §2) of one
// reading, cell by cell, as CSV, to check the model against the paper's figures.
#include <CLI/CLI.hpp>

namespace tessera {

void AddModelCommand(CLI::App& app);

}  // namespace tessera
