#pragma once
// The report of `bench warp`: the table on stdout and the JSON file (fields in
// docs/benchmarks.md).
#include <nlohmann/json.hpp>
#include <string>

#include "bench/WarpBenchmark.h"

namespace tessera {

// grid_text: the --grid-m text as the user gave it, for the header line.
void PrintWarpReport(const WarpBenchmarkOptions& o, const std::string& grid_text, const WarpBenchmarkResult& r);
nlohmann::json WarpReportJson(const WarpBenchmarkOptions& o, const WarpBenchmarkResult& r);

}  // namespace tessera
