#pragma once
// Where fusion's wall time goes, stage by stage (docs/fusion.md, "Where fusion's time
// goes"). StageTimes is one thread's (or one thread group's) accumulator; StageLaps
// feeds it by laps, each charging the time since the previous lap to a stage, so every
// nanosecond of the thread's wall time between its first and last lap lands in exactly
// one stage. Pure: the caller reads the clock (a steady-clock read per stage boundary,
// no system call), so the accounting can stay on without costing the hot path.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace tessera {

enum class FusionStage : uint8_t {
  kTake,      // the DDS readers drained into the per-sensor queues (Fast DDS's deserialisation included)
  kQueue,     // bookkeeping: the batch taken from the queues, per-sample counters, rates, latency
  kDecode,    // the wire form into the polar model
  kWarp,      // footprint, warp, safety radius, NaN check
  kAdd,       // the sequence and stamp rules and the add into the grid
  kLaneWait,  // the loop thread waits for another lane to finish the sample due
  kPublish,   // grid chunks with their deltas, rt/map_updates, rt/map, eviction
  kStatus,    // health checks, fusion and sensor status
  kWait,      // idle: the loop's WaitSet wait
};
inline constexpr size_t kFusionStageCount = 9;
// Every stage in the order above.
inline constexpr std::array<FusionStage, kFusionStageCount> kFusionStages = {
    FusionStage::kTake,     FusionStage::kQueue,   FusionStage::kDecode,
    FusionStage::kWarp,     FusionStage::kAdd,     FusionStage::kLaneWait,
    FusionStage::kPublish,  FusionStage::kStatus,  FusionStage::kWait};

// "take", "queue", "decode", "warp", "add", "lane_wait", "publish", "status", "wait"
// (the keys of the stats file's `stages`).
std::string_view ToString(FusionStage stage);

class StageTimes {
 public:
  // A negative duration (a caller's clock read out of order) counts as 0.
  void add(FusionStage stage, int64_t ns);
  int64_t ns(FusionStage stage) const { return ns_[static_cast<size_t>(stage)]; }
  int64_t totalNs() const;
  // All but the stages where the thread sleeps (kWait, kLaneWait): what its CPU time
  // should come close to.
  int64_t busyNs() const;
  StageTimes& operator+=(const StageTimes& other);

 private:
  std::array<int64_t, kFusionStageCount> ns_{};
};

class StageLaps {
 public:
  // (Re)starts the lap at now_ns without charging anything.
  void start(int64_t now_ns) {
    last_ns_ = now_ns;
    started_ = true;
  }
  // Charges now_ns minus the previous lap (or start) to `stage`; the first call
  // without a start() only starts.
  void lap(FusionStage stage, int64_t now_ns) {
    if (started_) times_.add(stage, now_ns - last_ns_);
    start(now_ns);
  }
  const StageTimes& times() const { return times_; }

 private:
  StageTimes times_;
  int64_t last_ns_ = 0;
  bool started_ = false;
};

}  // namespace tessera
