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
                   {"max_queue_depth", r.max_queue_depth},
                   {"overflow", r.overflow}};
  }
  return {{"received", s.received},
          {"fused", s.fused},
          {"cells_updated", s.cells_updated},
          {"dropped", s.dropped},
          {"rejected", s.rejected},
          {"identity_mismatch", s.identity_mismatch},
          {"source_status",
           {{"received", s.source_status_received},
            {"rejected", s.source_status_rejected},
            {"evicted", s.source_status_evicted}}},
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
          {"backend", s.backend},
          {"lanes", s.lanes},
          {"sensors", sensors}};
}

void WriteFusionStatsJson(const FusionStats& stats, const std::string& path) {
  if (path.empty()) return;
  std::ofstream(path) << ToJson(stats).dump(2) << "\n";
}

}  // namespace tessera
