#pragma once
// `bench fusion`: N simulated sensors publish through DDS to a real fusion process for
// a while; the result is what fusion took in, what it dropped, how long a model took
// from the sensor's write to the grid, and what the fusion process cost. Figures:
// docs/benchmarks.md and docs/fusion.md.
//
// The sensors are N DataWriters in threads of this process (one participant), not N
// processes: a hundred processes on a few cores would measure the scheduler more than
// fusion, and the DDS cost that matters (fusion's reader, deserialization, the loopback
// transport) is the same. Each sensor writes at its own phase (spread over the period,
// as unsynchronised sensors do) and drops a model whose write() times out, as a live
// sensor does. The models are precomputed SICK LMS-291 Dirac scans of the simulated car
// park (four corner mounts along the vehicle's loop), so the publishers cost little;
// sensor i uses corner i mod 4. Precomputing (and encoding) the samples once is
// legitimate: what is measured is fusion's side, and a real sensor builds its model on
// its own host. The bench's own CPU is reported as publishers_cpu_percent, so a reader
// can check it is not what limits the run.
//
// Several vehicles (--vehicles V): each carries `sensors` sensors and drives its own
// copy of the car park, the copies kVehicleSpacingM apart on a square grid, so that the
// site grows with V and no two vehicles' lasers (82 m) reach the same cells. Sharded
// (--shards N > 1): N fusion processes, `tessera fusion --shard I/N`, all subscribed
// to every model, as DDS delivers them without a filter; each is measured as the one
// unsharded fusion is, and the bench works out from the models' footprints what a
// transport that delivered each shard only the models touching it would have saved.
#include <sys/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/Expected.h"

namespace tessera {

// Apart enough that the footprints of two vehicles' 82 m lasers (164 m across) never meet.
inline constexpr double kVehicleSpacingM = 300.0;

struct FusionBenchmarkOptions {
  int sensors = 4;   // per vehicle
  int vehicles = 1;  // on a square grid of car parks kVehicleSpacingM apart
  int shards = 1;    // fusion processes, each `tessera fusion --shard I/N` (1: one, unsharded)
  std::string shard_delivery = "filtered";  // their --shard-delivery: filtered or every
  double rate_hz = 10.0;
  double duration_s = 10.0;
  // fusion's --backend: the default of `tessera fusion --backend`, so the benchmark
  // measures what a plain `tessera fusion` runs.
  std::string backend = "cpu";
  std::string gl_filter = "box";  // fusion's --gl-filter (with backend gl)
  std::string gl_grid = "gpu";    // fusion's --gl-grid (with backend gl): gpu or host
  // The benchmark's sensors are live (they drop a model whose write times out):
  // newest-wins measures the steady state; "auto" adds the switch-over transient.
  std::string overflow = "newest-wins";
  int lanes = 0;                   // fusion's --lanes (0: its default, one per hardware thread)
  std::string cpu_simd = "best";   // fusion's --cpu-simd
  std::optional<int> prefault_mb;  // fusion's --prefault-mb (unset: its default)
  std::optional<int> max_batch;    // fusion's --max-batch (unset: its default)
  int domain_id = 0;               // 0: 200 + pid % 30, apart from demos and tests
  int ticks = 50;                  // distinct precomputed scans per corner (5 s of the loop at 10 Hz)
  int resolvedDomain() const;
};

// The fusion process under test, started by the caller from the argv it is given.
class FusionProcess {
 public:
  virtual ~FusionProcess() = default;
  virtual pid_t pid() const = 0;
  virtual bool poll() = 0;  // true once it has exited
  virtual int exitStatus() const = 0;
  virtual int stop(double grace_s) = 0;  // SIGTERM, then SIGKILL after grace_s; the exit status
};
using SpawnFusionProcess = std::function<Expected<std::unique_ptr<FusionProcess>>(const std::vector<std::string>& argv)>;

struct FusionWriteFailure {
  int sensor = 0;
  double at_s = 0.0;        // since the start of publishing
  double blocked_ms = 0.0;  // how long write() took to fail
  uint32_t code = 0;        // Fast DDS's ReturnCode_t (10: RETCODE_TIMEOUT)
};

// One fusion process's share of a sharded run (of the only one when unsharded).
struct FusionShardResult {
  int shard = 0;
  double received_per_s = 0.0;    // models its service received, per second of publishing
  double fused_per_s = 0.0;       // from its status over the publishing window
  double cpu_ms_per_model = 0.0;  // its process CPU / its fused models
  // Of the models it judged (fused or foreign), those whose footprint touched none of its chunks.
  double foreign_share = 0.0;
  double cells_warped_per_model = 0.0;  // its warps' cells / its fused models (GridFuser's cells_warped)
  // From the footprints of the models written: the share of them a transport filtering
  // by ShardPartition::shardsTouching would deliver to this shard, and the foreign share
  // among those (0 by construction: the filter and the fuser ask the same footprint).
  double filtered_received_share = 0.0;
  double filtered_foreign_share = 0.0;
  // Measured: its --shard-delivery, and of the models its participant judged with the
  // content filter, the share the filter let through (1 with delivery "every").
  std::string delivery = "every";
  double received_share = 1.0;
};

struct FusionBenchmarkResult {
  int sensors = 0;  // all vehicles' together
  int vehicles = 1;
  double offered_per_s = 0.0;  // successful writes per second of the publishing window
  double fused_per_s = 0.0;    // from fusion's status over the publishing window
  uint64_t dropped = 0;        // fusion's queue drops plus failed writes
  nlohmann::json latency_p50_ms, latency_p99_ms;
  double cpu_percent = 0.0, rss_mb = 0.0, publishers_cpu_percent = 0.0;
  int fusion_lanes = 0;
  std::string cpu_simd;  // the cpu backend's row kernels in fusion (fusion/cpu/SimdLevel.h)
  uint64_t written = 0;  // models the publishers wrote (write() returned OK)
  uint64_t write_failures = 0;
  uint64_t fused = 0;     // fusion's total, its final flush included
  uint64_t rejected = 0;  // fusion's total
  // written - fused - fusion's queue drops - rejected: still in DDS (never taken)
  // when fusion stopped.
  int64_t in_flight_end = 0;
  double fusion_cpu_ms_per_model = 0.0;  // fusion's process CPU from its loop's start to its end / fused
  double warp_ms_median = 0.0;           // fusion's warp time per model (its stats' warp_ms.p50)
  nlohmann::json stages, threads_cpu_ms;  // fusion's stats' (docs/fusion.md, "Where fusion's time goes")
  std::vector<FusionWriteFailure> failures;  // the first few, by time
  nlohmann::json fusion_stats;               // fusion's own --stats-json (shard 0's when sharded)
  // Sharded, the fields above sum the N processes (fused, rejected, dropped, in_flight_end,
  // fused_per_s, cpu_percent, rss_mb; fusion_cpu_ms_per_model is their CPU over their
  // fused models, so a model fused by two shards counts twice) or are shard 0's
  // (latency, warp, stages, threads). One entry per process, the unsharded one included.
  std::vector<FusionShardResult> shards;
  // Sharded: per super-tile size (chunks), each shard's foreign share that the models
  // written would have had (from their footprints), and the share touching several shards.
  nlohmann::json super_tile_study;
};

// What the bench measured itself, before fusion's stats are read.
struct FusionRunMeasurements {
  int sensors = 0;  // all vehicles' together
  uint64_t write_attempts = 0, write_failures = 0;
  double publishing_s = 0.0;  // from the first write's due time to the last thread's end
  double status_span_s = 0.0;  // between fusion's status samples bracketing the publishing
  uint64_t status_fused = 0;   // models fused within that span, by those status samples
  double fusion_cpu_s = 0.0, publishers_cpu_s = 0.0;  // over the publishing window
  double fusion_rss_mb = 0.0;
};

// The result from the measurements and fusion's --stats-json (fields it lacks read 0).
FusionBenchmarkResult SummariseFusionRun(const FusionRunMeasurements& m, nlohmann::json fusion_stats);

Expected<FusionBenchmarkResult> RunFusionBenchmark(const FusionBenchmarkOptions& o, const SpawnFusionProcess& spawn);

}  // namespace tessera
