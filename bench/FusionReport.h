#pragma once
// The report of `bench fusion`: the result JSON (keys in the documented order,
// docs/benchmarks.md) and the diagnostics on stderr.
#include <nlohmann/json.hpp>

#include "bench/FusionBenchmark.h"

namespace tessera {

nlohmann::ordered_json FusionReportJson(const FusionBenchmarkResult& r);
// What fusion received and fused, the seconds with a slow model, the failed writes.
void PrintFusionDiagnostics(const FusionBenchmarkResult& r, double slow_model_ms);

}  // namespace tessera
