#pragma once
// The report of `bench wavelet`: the summary on stdout and the JSON file (fields in
// bench/WaveletBenchmark.h and docs/wavelet.md).
#include <nlohmann/json.hpp>
#include <string>

#include "bench/WaveletBenchmark.h"

namespace tessera {

// method_name: the --method text as the user gave it, for the summary line.
void PrintWaveletReport(const WaveletBenchmarkOptions& o, const std::string& method_name, const WaveletBenchmarkResult& r);
nlohmann::json WaveletReportJson(const WaveletBenchmarkOptions& o, const WaveletBenchmarkResult& r);

}  // namespace tessera
