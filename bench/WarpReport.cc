#include "bench/WarpReport.h"

#include <cstdio>
#include <string>

#include "bench/MachineDescription.h"

namespace tessera {

void PrintWarpReport(const WarpBenchmarkOptions& o, const std::string& grid_text, const WarpBenchmarkResult& r) {
  std::printf("%d scans from %s into %lld x %lld cells of %g m (%s)\n", r.scans, o.log_path.c_str(),
              static_cast<long long>(o.widthCells()), static_cast<long long>(o.heightCells()), o.cell_m,
              grid_text.c_str());
  std::printf("cpu row kernels: %s\n", std::string(cpu::SimdLevelName(cpu::ResolveSimdLevel(o.cpu_simd))).c_str());
  // The errors are differences of log-odds (the grid's own unit), not probabilities.
  std::printf("%-14s %23s %22s %11s %11s %24s %15s\n", "method", "mean_abs_err (log-odds)", "max_abs_err (log-odds)",
              "median_ms", "p90_ms", "mean_err_>=3m (log-odds)", "median_cpu_ms");
  for (const WarpMethodRow& m : r.rows)
    std::printf("%-14s %23.4f %22.3f %11.3f %11.3f %24.4f %15.3f\n", m.name.c_str(), m.mean_abs_err, m.max_abs_err,
                m.median_ms, m.p90_ms, m.far_mean_abs_err, m.median_cpu_ms);
  if (o.batch > 0) {
    std::printf("in batches of %d (gl kinds: into the grid kept on the GPU, changed chunks read back):\n", o.batch);
    for (const WarpMethodRow& m : r.rows) {
      std::printf("  %-14s per_model_ms %.3f (unclamped %.3f)", m.name.c_str(), m.per_model_ms, m.per_model_ms_unclamped);
      if (m.readback_chunks_per_batch > 0.0) std::printf(", %.0f chunks read back per batch", m.readback_chunks_per_batch);
      if (!m.batch_kernel.empty()) std::printf(", %s kernel", m.batch_kernel.c_str());
      std::printf("\n");
    }
  }
  std::printf("error cells (touched by any method, all scans): %lld, of which %lld at 3 m or more\n",
              static_cast<long long>(r.error_cells), static_cast<long long>(r.far_error_cells));
  std::printf("exact with its weights cached (same pose again): median %.3f ms, p90 %.3f ms\n",
              r.exact_cached_median_ms, r.exact_cached_p90_ms);
  for (const std::string& line : r.comparator_summaries) std::printf("%s\n", line.c_str());
}

nlohmann::json WarpReportJson(const WarpBenchmarkOptions& o, const WarpBenchmarkResult& r) {
  nlohmann::json j;
  j["machine"] = MachineDescription();
  j["commit"] = CommitDescription();
  j["error_unit"] = "log-odds";  // of mean_abs_err and max_abs_err in results[]
  j["cpu_simd"] = std::string(cpu::SimdLevelName(cpu::ResolveSimdLevel(o.cpu_simd)));
  j["grid"] = {{"width_m", o.width_m},         {"height_m", o.height_m},          {"cell_m", o.cell_m},
               {"width_cells", o.widthCells()}, {"height_cells", o.heightCells()}};
  j["results"] = nlohmann::json::array();
  for (const WarpMethodRow& m : r.rows) {
    nlohmann::json e = {{"name", m.name},
                        {"mean_abs_err", m.mean_abs_err},
                        {"max_abs_err", m.max_abs_err},
                        {"median_ms", m.median_ms},
                        {"p90_ms", m.p90_ms},
                        {"median_cpu_ms", m.median_cpu_ms}};
    if (o.batch > 0) {
      e["batch"] = m.batch;
      e["per_model_ms"] = m.per_model_ms;
      e["per_model_ms_unclamped"] = m.per_model_ms_unclamped;
      e["readback_chunks_per_batch"] = m.readback_chunks_per_batch;
      if (!m.batch_kernel.empty()) e["batch_kernel"] = m.batch_kernel;
    }
    j["results"].push_back(std::move(e));
  }
  return j;
}

}  // namespace tessera
