#pragma once
// `bench wire`: the size on the wire of one scan's sensor model sample (the wire
// budget of docs/design.md), for piecewise-constant (Dirac) and Gaussian models, on
// real SICK scans, with the quantisation error. Figures: docs/benchmarks.md.
#include <nlohmann/json.hpp>
#include <string>

#include "core/Expected.h"

namespace tessera {

struct WireBenchmarkOptions {
  std::string log_path;
  int scans = 50;
  double cell_m = 0.05;  // radial cell size
};

// The report: the log, the model geometry, the budget, and per model the sample sizes
// (median, p90, max), the worst quantisation error and the model build time.
Expected<nlohmann::json> RunWireBenchmark(const WireBenchmarkOptions& o);

}  // namespace tessera
