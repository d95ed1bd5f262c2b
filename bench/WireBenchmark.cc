#include "bench/WireBenchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "components/TelemetricScanModel.h"
#include "dds/SensorModelCodec.h"

namespace tessera {

namespace {

struct SizeStats {
  std::vector<double> bytes;
  std::vector<double> build_ms;  // scan -> polar model
  double max_err = 0.0;
  nlohmann::json summary(const std::string& name) {
    std::sort(bytes.begin(), bytes.end());
    const auto at = [&](double q) { return bytes.empty() ? 0.0 : bytes[static_cast<size_t>(q * (bytes.size() - 1))]; };
    std::sort(build_ms.begin(), build_ms.end());
    const double ms_median = build_ms.empty() ? 0.0 : build_ms[build_ms.size() / 2];
    return {{"name", name}, {"bytes_median", at(0.5)}, {"bytes_p90", at(0.9)}, {"bytes_max", at(1.0)},
            {"max_quantisation_error", max_err}, {"scans", bytes.size()}, {"model_ms_median", ms_median}};
  }
};

// Encodes, decodes and records the size and the worst |decoded - original|.
void Measure(const SensorModelSample& s, SizeStats& st) {
  msg::SensorModel m;
  SensorModelCodecOptions codec;
  if (!EncodeSensorModel(s, codec, m).ok()) return;
  st.bytes.push_back(static_cast<double>(SerializedSize(m)));
  auto back = DecodeSensorModel(m);
  if (!back) return;
  const PolarModel& a = s.model;
  for (int b = 0; b < a.beams().beam_count; ++b)
    for (int i = 0; i < a.radial().cell_count; ++i) {
      const float x = a.at(b, i), y = back->model.at(b, i);
      if (std::isfinite(x)) st.max_err = std::max(st.max_err, static_cast<double>(std::abs(x - y)));
    }
}

}  // namespace

Expected<nlohmann::json> RunWireBenchmark(const WireBenchmarkOptions& o) {
  auto reader = CarmenLogReader::Open(o.log_path);
  if (!reader) return reader.error();
  DiracModelOptions dirac;
  dirac.range_cell_m = o.cell_m;
  SizeStats dirac_stats, gauss_stats;
  // The general model with a Gaussian elementary model (σ = 0.027 m, the LMS-291's),
  // as `tessera laser --elementary gaussian` runs it.
  TelemetricModelOptions to;
  to.elementary = ElementaryModel::kGaussian;
  to.sigma_m = 0.027;
  to.prior_empty = dirac.prior_empty;
  to.p_on = dirac.p_on;
  to.cell_m = o.cell_m;
  to.cells = static_cast<int>(std::ceil(81.91 / o.cell_m));
  auto gauss = TelemetricScanModel::Create(to, dirac.no_return);
  if (!gauss) return gauss.error();
  using Clock = std::chrono::steady_clock;
  const auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  int beams = 0, cells = 0;
  for (int n = 0; n < o.scans; ++n) {
    auto scan = reader->nextScan();
    if (!scan) break;
    const auto t0 = Clock::now();
    auto model = BuildDiracModel(scan->scan, dirac);
    const auto t1 = Clock::now();
    if (!model) continue;
    dirac_stats.build_ms.push_back(ms(t0, t1));
    beams = model->beams().beam_count;
    cells = model->radial().cell_count;
    SensorModelSample s;
    s.sensor_id = "bench";
    s.sequence = static_cast<uint64_t>(n + 1);
    s.model = *model;
    Measure(s, dirac_stats);
    const auto t2 = Clock::now();
    auto g = gauss->build(scan->scan);
    const auto t3 = Clock::now();
    if (!g) continue;
    gauss_stats.build_ms.push_back(ms(t2, t3));
    s.model = std::move(*g);
    Measure(s, gauss_stats);
  }
  nlohmann::json out = {{"log", o.log_path},
                        {"beams", beams},
                        {"cell_m", o.cell_m},
                        {"cells_per_beam", cells},
                        {"value_quantum", SensorModelCodecOptions{}.value_quantum},
                        {"dense_float32_bytes", 4.0 * beams * cells},
                        {"budget_bytes", 16384},
                        {"models", {dirac_stats.summary("dirac"), gauss_stats.summary("gaussian")}}};
  return out;
}

}  // namespace tessera
