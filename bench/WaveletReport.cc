#include "bench/WaveletReport.h"

#include <cstdio>

#include "bench/MachineDescription.h"

namespace tessera {

void PrintWaveletReport(const WaveletBenchmarkOptions& o, const std::string& method_name, const WaveletBenchmarkResult& r) {
  for (const WaveletCompressedRow& c : r.compressed)
    std::printf("compress(%g): %lld B, saved %.2f%%, max |diff| %.3g (bound %.3g)\n", c.threshold,
                static_cast<long long>(c.bytes_wavelet), 100.0 * c.saved_fraction, c.max_abs_diff, c.max_error_bound);
  std::printf("%s: %lld scans, bbox %lld x %lld cells of %g m, %lld observed\n", o.log_path.c_str(),
              static_cast<long long>(r.scans), static_cast<long long>(r.bbox.max_x - r.bbox.min_x),
              static_cast<long long>(r.bbox.max_y - r.bbox.min_y), o.cell_m, static_cast<long long>(r.observed_cells));
  std::printf("dense %lld B, wavelet %lld B (%zu nodes): saved %.2f%%; insert median %.3f ms (%s), query median "
              "%.1f ns, max |diff| %.3g, observed mismatch %lld\n",
              static_cast<long long>(r.bytes_dense), static_cast<long long>(r.bytes_wavelet), r.nodes,
              100.0 * r.saved_fraction, r.insert_ms_median, method_name.c_str(), r.query_ns_median, r.max_abs_diff,
              static_cast<long long>(r.observed_mismatch));
  if (o.compare_algorithms)
    std::printf("same scans: Algorithm 1 median %.3f ms (max |diff| %.3g vs the unclamped sum), Algorithm 2 median "
                "%.3f ms (max |diff| %.3g vs the clamped fusion): Algorithm 2 %.2fx faster\n",
                r.algorithm1_ms_median, r.algorithm1_max_abs_diff, r.algorithm2_ms_median, r.algorithm2_max_abs_diff,
                r.algorithm2_speedup);
}

nlohmann::json WaveletReportJson(const WaveletBenchmarkOptions& o, const WaveletBenchmarkResult& r) {
  const int64_t width = r.bbox.max_x - r.bbox.min_x, height = r.bbox.max_y - r.bbox.min_y;
  nlohmann::json j;
  j["cells_dense"] = r.cells_dense;
  j["bytes_dense"] = r.bytes_dense;
  j["bytes_wavelet"] = r.bytes_wavelet;
  j["saved_fraction"] = r.saved_fraction;
  j["insert_ms_median"] = r.insert_ms_median;
  j["query_ns_median"] = r.query_ns_median;
  j["max_abs_diff"] = r.max_abs_diff;
  j["log"] = o.log_path;
  j["cell_m"] = o.cell_m;
  j["method"] = o.method == WaveletInsertMethod::kLazy ? "lazy (WaveletMap::rasterize, Algorithm 2, clamp 7)"
                : o.method == WaveletInsertMethod::kExhaustive
                    ? "exhaustive (WaveletMap::rasterize, Algorithm 1, linear; dense reference unclamped)"
                : o.method == WaveletInsertMethod::kPatch ? "patch (addPatch of clamped_new - old)"
                : o.method == WaveletInsertMethod::kFuse  ? "fuse (fusePatch of the update, clamp 7)"
                                                          : "live (laser model, fusion, the gateway's MapFeed)";
  j["model"] = o.model == WaveletScanModel::kDirac ? "dirac (BuildDiracModel)"
                                                   : "paper (001 eq. 8: l_emp -5.46, l_occ 16.97)";
  j["scans"] = r.scans;
  j["scans_rejected"] = r.scans_rejected;
  j["scans_without_update"] = r.scans_without_update;
  j["bbox_cells"] = {{"min_x", r.bbox.min_x}, {"min_y", r.bbox.min_y}, {"width", width}, {"height", height}};
  j["observed_cells"] = r.observed_cells;
  j["observed_fraction_of_bbox"] = static_cast<double>(r.observed_cells) / static_cast<double>(r.cells_dense);
  j["observed_mismatch"] = r.observed_mismatch;
  j["observed_at_clamp_min"] = r.observed_at_clamp_min;
  j["observed_at_clamp_max"] = r.observed_at_clamp_max;
  j["nonuniform_blocks_level_1_to_6"] = r.nonuniform_blocks_level_1_to_6;
  j["nodes"] = r.nodes;
  j["nodes_by_level"] = r.nodes_by_level;
  j["root_level"] = r.root_level;
  j["bytes_wavelet_before_compact"] = r.bytes_wavelet_before_compact;
  j["bytes_dense_worldgrid_chunks"] = r.bytes_dense_worldgrid_chunks;
  j["dense_insert_ms_median"] = r.dense_insert_ms_median;
  j["replay_s"] = r.replay_s;
  if (o.method == WaveletInsertMethod::kLazy || o.method == WaveletInsertMethod::kExhaustive) {
    j["raster_cells_evaluated"] = r.raster_cells_evaluated;
    j["raster_lazy_stops"] = r.raster_lazy_stops;
    j["raster_uniform_updates"] = r.raster_uniform_updates;
  }
  if (o.compare_algorithms) {
    j["algorithm1_ms_median"] = r.algorithm1_ms_median;
    j["algorithm2_ms_median"] = r.algorithm2_ms_median;
    j["algorithm2_speedup"] = r.algorithm2_speedup;
    j["algorithm1_max_abs_diff"] = r.algorithm1_max_abs_diff;
    j["algorithm2_max_abs_diff"] = r.algorithm2_max_abs_diff;
    j["algorithm1_cells_evaluated"] = r.algorithm1_cells_evaluated;
    j["algorithm2_cells_evaluated"] = r.algorithm2_cells_evaluated;
  }
  if (o.method == WaveletInsertMethod::kLive) {
    j["live_replay_hz"] = o.live_replay_hz;
    j["live_bytes_wavelet_compacted"] = r.live_bytes_wavelet_compacted;
    j["live_scans_fused"] = r.live_scans_fused;
    j["live_scans_rejected"] = r.live_scans_rejected;
    j["live_chunks_evicted"] = r.live_chunks_evicted;
    j["live_chunks_published"] = r.live_chunks_published;
    j["live_publications"] = r.live_publications;
    j["live_apply_ms_per_scan_mean"] = r.live_apply_ms_per_scan_mean;
    j["live_max_abs_diff_vs_published"] = r.live_max_abs_diff_vs_published;
    j["live_observed_mismatch_vs_published"] = r.live_observed_mismatch_vs_published;
    j["live_cells_off_published"] = r.live_cells_off_published;
    j["live_cells_off_published_never_evicted"] = r.live_cells_off_published_never_evicted;
    j["live_compactions"] = r.live_compactions;
    j["live_compaction_ms_total"] = r.live_compaction_ms_total;
    j["live_compaction_ms_last"] = r.live_compaction_ms_last;
    j["live_bytes_wavelet_rebuilt"] = r.live_bytes_wavelet_rebuilt;
    j["live_nodes_rebuilt"] = r.live_nodes_rebuilt;
    j["live_published_nonuniform_blocks_level_1_to_6"] = r.live_published_nonuniform_blocks_level_1_to_6;
  }
  if (!o.compress_thresholds.empty()) {
    j["compressed"] = nlohmann::json::array();
    for (const WaveletCompressedRow& c : r.compressed)
      j["compressed"].push_back({{"threshold", c.threshold},
                                 {"bytes_wavelet", c.bytes_wavelet},
                                 {"saved_fraction", c.saved_fraction},
                                 {"nodes", c.nodes},
                                 {"max_abs_diff", c.max_abs_diff},
                                 {"max_error_bound", c.max_error_bound},
                                 {"observed_mismatch", c.observed_mismatch}});
  }
  j["machine"] = MachineDescription();
  return j;
}

}  // namespace tessera
