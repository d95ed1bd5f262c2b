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

#include "fusion/StageTimes.h"

namespace tessera {

// CPU time the OS charged to fusion's threads (fusion/ThreadCpu.h) from the loop's
// start to its finish (FusionService::start() and finish()), the span of the stage
// times. "Other" is the process less the loop and the lanes: Fast DDS's own threads
// and the signal watcher.
struct FusionThreadsCpu {
  bool measured = false;
  double loop_ms = 0.0, lanes_ms = 0.0, process_ms = 0.0;
  double otherMs() const { return process_ms - loop_ms - lanes_ms; }
};

struct FusionSensorStats {
  uint64_t received = 0;
  uint64_t fused = 0;
  uint64_t dropped = 0;
  uint64_t rejected = 0;
  uint64_t source_gaps = 0;
  uint64_t foreign = 0;  // sharded: its samples that touched no chunk of this shard
  uint64_t not_delivered = 0;  // filtered delivery: sequence numbers that never reached this shard
  size_t max_queue_depth = 0;
  std::string overflow;
};

struct FusionStats {
  uint64_t received = 0;
  uint64_t fused = 0;
  uint64_t cells_updated = 0;
  uint64_t cells_warped = 0;  // cells the warps wrote (sharded: of this shard's rows only, GridFuser.h)
  uint64_t dropped = 0;
  uint64_t rejected = 0;           // every rejection, identity_mismatch included
  uint64_t identity_mismatch = 0;  // sensor_id not the writer's bound id (DDS Security, dds/SensorIdentity.h)
  // Sharded (GridFuserOptions::shard): this process's shard of shard_count (1:
  // unsharded), and the samples received whose footprint touches none of its chunks,
  // skipped before the warp and not in `fused`.
  int shard_index = 0, shard_count = 1;
  uint64_t received_foreign = 0;
  std::string delivery = "every";  // ToString(ModelDelivery)
  // Filtered delivery: models the transport's filter judged for this shard and
  // withheld (they could not touch it), never received by the service. Set by the
  // transport's adapter (dds/ShardModelFilter.h), 0 elsewhere.
  uint64_t filter_judged = 0, filter_withheld = 0;
  // tessera/source_status samples: taken, refused (empty id, a negative or non-finite
  // transform age), and sensors forgotten to keep at most kMaxSourceSensors.
  uint64_t source_status_received = 0;
  uint64_t source_status_rejected = 0;
  uint64_t source_status_evicted = 0;
  // Vehicles (FusionService, "vehicles"): those with a window, writers' USER_DATA
  // tags with a bad name, samples of vehicles beyond kMaxVehicles, writers beyond
  // kMaxVehicleWriters.
  size_t vehicles = 0;
  uint64_t vehicle_tags_malformed = 0, vehicle_samples_refused = 0, vehicle_writers_refused = 0;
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
  // Wall time by stage (fusion/StageTimes.h) since the loop started: the loop
  // thread's (lane 0 included), and decode and warp on the other lanes.
  StageTimes loop_stages, lane_stages;
  // Warp time per warped sample, every lane.
  double warp_ms_p50 = 0.0, warp_ms_p99 = 0.0;
  uint64_t warp_count = 0;
  FusionThreadsCpu threads_cpu;
  std::string backend;
  int lanes = 0;
  // Where the grid of the region being observed lives ("host" or "backend", GridResidence)
  // and, on the backend, FuserCounters' resident_* counters.
  std::string grid_residence = "host";
  uint64_t resident_models = 0, resident_host_fallbacks = 0, resident_region_loads = 0,
           resident_batch_failures = 0, resident_models_unread = 0,
           resident_region_moves = 0;
  std::map<std::string, FusionSensorStats> sensors;
};

nlohmann::json ToJson(const FusionStats& stats);
// Writes ToJson(stats) to path (nothing when path is empty).
void WriteFusionStatsJson(const FusionStats& stats, const std::string& path);

}  // namespace tessera
