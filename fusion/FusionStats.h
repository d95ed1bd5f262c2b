#pragma once
// The fusion service's counters at one moment, and the --stats-json file made of
// them (read by `tessera bench fusion` and the integration tests: the JSON field
// names are a contract).
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tessera {

struct FusionSensorStats {
  uint64_t received = 0;
  uint64_t fused = 0;
  uint64_t dropped = 0;
  uint64_t rejected = 0;
  uint64_t source_gaps = 0;
  size_t max_queue_depth = 0;
  std::string overflow;
};

struct FusionStats {
  uint64_t received = 0;
  uint64_t fused = 0;
  uint64_t cells_updated = 0;
  uint64_t dropped = 0;
  uint64_t rejected = 0;           // every rejection, identity_mismatch included
  uint64_t identity_mismatch = 0;  // sensor_id not the writer's bound id (DDS Security, dds/SensorIdentity.h)
  // tessera/source_status samples: taken, refused (empty id, a negative or non-finite
  // transform age), and sensors forgotten to keep at most kMaxSourceSensors.
  uint64_t source_status_received = 0;
  uint64_t source_status_rejected = 0;
  uint64_t source_status_evicted = 0;
  double latency_p50_ms = 0.0;
  double latency_p99_ms = 0.0;
  uint64_t latency_count = 0;
  std::vector<double> latency_max_ms_per_s;  // the worst latency of each second since the first fused sample
  size_t chunks_resident = 0;
  uint64_t chunks_evicted = 0;
  uint64_t maps_published = 0;
  uint64_t map_updates_published = 0;
  uint64_t world_update_samples = 0;
  uint64_t world_update_chunks = 0;
  uint64_t world_update_bytes = 0;
  std::string backend;
  int lanes = 0;
  std::map<std::string, FusionSensorStats> sensors;
};

nlohmann::json ToJson(const FusionStats& stats);
// Writes ToJson(stats) to path (nothing when path is empty).
void WriteFusionStatsJson(const FusionStats& stats, const std::string& path);

}  // namespace tessera
