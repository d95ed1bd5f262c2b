#include "bench/FusionReport.h"

#include <cstdio>
#include <string>

namespace tessera {

namespace {
nlohmann::ordered_json ShardsJson(const std::vector<FusionShardResult>& shards) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const FusionShardResult& s : shards)
    out.push_back({{"shard", s.shard},
                   {"received_per_s", s.received_per_s},
                   {"fused_per_s", s.fused_per_s},
                   {"cpu_ms_per_model", s.cpu_ms_per_model},
                   {"foreign_share", s.foreign_share},
                   {"cells_warped_per_model", s.cells_warped_per_model},
                   {"delivery", s.delivery},
                   {"received_share", s.received_share},
                   // Had the transport delivered this shard only the models touching it.
                   {"filtered", {{"received_share", s.filtered_received_share},
                                 {"foreign_share", s.filtered_foreign_share}}}});
  return out;
}
}  // namespace

nlohmann::ordered_json FusionReportJson(const FusionBenchmarkResult& r) {
  return {{"sensors", r.sensors},
          {"offered_per_s", r.offered_per_s},
          {"fused_per_s", r.fused_per_s},
          {"dropped", r.dropped},
          {"latency_ms", {{"p50", r.latency_p50_ms}, {"p99", r.latency_p99_ms}}},
          {"cpu_percent", r.cpu_percent},
          {"rss_mb", r.rss_mb},
          // The simulated sensors (this process: N writers and their DDS threads), so a
          // reader can see that publishing is not what limits the measurement.
          {"publishers_cpu_percent", r.publishers_cpu_percent},
          {"fusion_lanes", r.fusion_lanes},
          {"cpu_simd", r.cpu_simd},
          // Every model written is fused, dropped by fusion's queues, rejected, or
          // still in DDS at the end: written = fused + (dropped - write_failures) +
          // rejected + in_flight_end (a failed write was never written).
          {"written", r.written},
          {"write_failures", r.write_failures},
          {"fused", r.fused},
          {"rejected", r.rejected},
          {"in_flight_end", r.in_flight_end},
          {"fusion_cpu_ms_per_model", r.fusion_cpu_ms_per_model},
          {"warp_ms_median", r.warp_ms_median},
          {"stages", r.stages},
          {"threads_cpu_ms", r.threads_cpu_ms},
          {"vehicles", r.vehicles},
          {"shards", ShardsJson(r.shards)},
          {"super_tile_study", r.super_tile_study},
          // Fusion's own account of its backend and where its grid lived (its --stats-json).
          {"backend", r.fusion_stats.contains("backend") ? r.fusion_stats["backend"] : nlohmann::json()},
          {"grid", r.fusion_stats.contains("grid") ? r.fusion_stats["grid"] : nlohmann::json()}};
}

void PrintFusionDiagnostics(const FusionBenchmarkResult& r, double slow_model_ms) {
  const nlohmann::json& fs = r.fusion_stats;
  const double fused_total = fs.contains("fused") ? fs["fused"].get<double>() : 0.0;
  const double cells_total = fs.contains("cells_updated") ? fs["cells_updated"].get<double>() : 0.0;
  std::fprintf(stderr,
               "tessera bench fusion: %s (fusion: %s received, %s fused, %s queue drops, %.0f cells updated per fused "
               "model; %llu write timeouts)\n",
               FusionReportJson(r).dump().c_str(), fs["received"].dump().c_str(), fs["fused"].dump().c_str(),
               fs["dropped"].dump().c_str(), fused_total > 0 ? cells_total / fused_total : 0.0,
               static_cast<unsigned long long>(r.write_failures));
  // Which seconds of fusion's run had a slow model, from the per-second worst latency
  // in fusion's stats: a tail at the start is the cold start (docs/fusion.md), one
  // later is a stall.
  if (fs.contains("latency_max_ms_per_s") && fs["latency_max_ms_per_s"].is_array()) {
    std::string slow;
    const auto& per_s = fs["latency_max_ms_per_s"];
    for (size_t k = 0; k < per_s.size(); ++k)
      if (per_s[k].is_number() && per_s[k].get<double>() > slow_model_ms)
        slow += " " + std::to_string(k) + " (" + std::to_string(static_cast<int>(per_s[k].get<double>())) + " ms)";
    std::fprintf(stderr, "tessera bench fusion: seconds of the run with a model over %.0f ms:%s\n", slow_model_ms,
                 slow.empty() ? " none" : slow.c_str());
  }
  for (const FusionWriteFailure& f : r.failures)
    std::fprintf(stderr, "tessera bench fusion: write failed: sensor %d at %.3f s after %.1f ms, return code %u\n",
                 f.sensor, f.at_s, f.blocked_ms, f.code);
}

}  // namespace tessera
