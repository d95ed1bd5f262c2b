#include "fusion/FusionStats.h"

#include <fstream>

namespace tessera {

nlohmann::json ToJson(const FusionStats& s) {
  nlohmann::json sensors = nlohmann::json::object();
  for (const auto& [id, r] : s.sensors) {
    sensors[id] = {{"received", r.received},
                   {"fused", r.fused},
                   {"dropped", r.dropped},
                   {"rejected", r.rejected},
                   {"source_gaps", r.source_gaps},
                   {"foreign", r.foreign},
                   {"not_delivered", r.not_delivered},
                   {"max_queue_depth", r.max_queue_depth},
                   {"overflow", r.overflow}};
  }
  // Per stage: loop thread plus lanes, and per fused sample, so a stage's share of
  // a model's cost reads directly (docs/fusion.md, "Where fusion's time goes").
  nlohmann::json stages = nlohmann::json::object();
  const double models = static_cast<double>(s.fused);
  for (FusionStage stage : kFusionStages) {
    const double loop_ms = static_cast<double>(s.loop_stages.ns(stage)) * 1e-6;
    const double lanes_ms = static_cast<double>(s.lane_stages.ns(stage)) * 1e-6;
    stages[std::string(ToString(stage))] = {{"total_ms", loop_ms + lanes_ms},
                                            {"per_model_us", models > 0 ? (loop_ms + lanes_ms) * 1e3 / models : 0.0},
                                            {"loop_ms", loop_ms},
                                            {"lanes_ms", lanes_ms}};
  }
  const FusionThreadsCpu& cpu = s.threads_cpu;
  return {{"received", s.received},
          {"fused", s.fused},
          {"cells_updated", s.cells_updated},
          {"cells_warped", s.cells_warped},
          {"dropped", s.dropped},
          {"rejected", s.rejected},
          {"identity_mismatch", s.identity_mismatch},
          {"shard", {{"index", s.shard_index}, {"count", s.shard_count}, {"delivery", s.delivery}}},
          {"received_foreign", s.received_foreign},
          {"filter", {{"judged", s.filter_judged}, {"withheld", s.filter_withheld}}},
          {"source_status",
           {{"received", s.source_status_received},
            {"rejected", s.source_status_rejected},
            {"evicted", s.source_status_evicted}}},
          {"vehicles",
           {{"count", s.vehicles},
            {"tags_malformed", s.vehicle_tags_malformed},
            {"samples_refused", s.vehicle_samples_refused},
            {"writers_refused", s.vehicle_writers_refused}}},
          {"latency_ms", {{"p50", s.latency_p50_ms}, {"p99", s.latency_p99_ms}, {"count", s.latency_count}}},
          {"latency_max_ms_per_s", s.latency_max_ms_per_s},
          {"chunks_resident", s.chunks_resident},
          {"chunks_evicted", s.chunks_evicted},
          {"maps_published", s.maps_published},
          {"map_updates_published", s.map_updates_published},
          {"world_map_updates",
           {{"samples", s.world_update_samples},
            {"chunks", s.world_update_chunks},
            {"serialized_bytes", s.world_update_bytes}}},
          {"stages", stages},
          // What the stages where a thread runs add up to, to hold against threads_cpu_ms.
          {"stages_busy_ms",
           {{"loop", static_cast<double>(s.loop_stages.busyNs()) * 1e-6},
            {"lanes", static_cast<double>(s.lane_stages.busyNs()) * 1e-6}}},
          {"threads_cpu_ms",
           {{"measured", cpu.measured},
            {"loop", cpu.loop_ms},
            {"lanes", cpu.lanes_ms},
            {"other", cpu.otherMs()},
            {"process", cpu.process_ms}}},
          {"warp_ms", {{"p50", s.warp_ms_p50}, {"p99", s.warp_ms_p99}, {"count", s.warp_count}}},
          {"backend", s.backend},
          {"lanes", s.lanes},
          {"grid",
           {{"residence", s.grid_residence},
            {"resident_models", s.resident_models},
            {"host_fallbacks", s.resident_host_fallbacks},
            {"region_loads", s.resident_region_loads},
            {"region_moves", s.resident_region_moves},
            {"batch_failures", s.resident_batch_failures},
            {"unread_models", s.resident_models_unread}}},
          {"sensors", sensors}};
}

void WriteFusionStatsJson(const FusionStats& stats, const std::string& path) {
  if (path.empty()) return;
  // Sensor ids are bytes from the wire: any that are not UTF-8 are written as U+FFFD.
  std::ofstream(path) << ToJson(stats).dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
}

}  // namespace tessera
