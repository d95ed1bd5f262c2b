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

struct FusionBenchmarkOptions {
  int sensors = 4;
  double rate_hz = 10.0;
  double duration_s = 10.0;
  // fusion's --backend: the default of `tessera fusion --backend`, so the benchmark
  // measures what a plain `tessera fusion` runs.
  std::string backend = "cpu";
  // The benchmark's sensors are live (they drop a model whose write times out):
  // newest-wins measures the steady state; "auto" adds the switch-over transient.
  std::string overflow = "newest-wins";
  int lanes = 0;                   // fusion's --lanes (0: its default, one per hardware thread)
  std::string cpu_simd = "best";   // fusion's --cpu-simd
  std::optional<int> prefault_mb;  // fusion's --prefault-mb (unset: its default)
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

struct FusionBenchmarkResult {
  int sensors = 0;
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
  nlohmann::json fusion_stats;               // fusion's own --stats-json
};

// What the bench measured itself, before fusion's stats are read.
struct FusionRunMeasurements {
  int sensors = 0;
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
