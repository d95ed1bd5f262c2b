#pragma once
// Per-sensor bounded queues between the DDS drain and the fusing loop.
//
// Why per sensor: one DDS reader history is shared by every sensor, so a sensor
// that outruns fusion (a log replayed fast) would make every other sensor wait
// behind its backlog. Here each sensor has its own queue of at most
// `capacity_per_sensor` samples and the fusing loop takes from the queues in
// round-robin order, so a sensor waits behind at most one sample of each other
// sensor, whatever the others offer.
//
// Two overflow policies, per sensor (fusion decides which; docs/fusion.md):
//  - kNewestWins (live sensors): the drain always takes the sensor's samples from
//    DDS promptly, so its writer never blocks; a push into a full queue (bound
//    newest_wins_capacity) drops the OLDEST queued sample and counts it. A fresh
//    scan is worth more than a stale one.
//  - kBackPressure (log replays, nothing may be lost): the drain takes at most
//    room() samples (bound capacity_per_sensor), so while the queue is full the sensor's samples stay in DDS,
//    its KEEP_ALL history fills and its writer's write() blocks: the replay is
//    paced by fusion and loses nothing. Pushing into a full back-pressure queue is
//    a broken invariant (the drain asked room() first).
//
// Memory: at most capacity_per_sensor samples per sensor, whatever arrives (a burst
// of 10,000 leaves newest_wins_capacity samples; tests/fusion/SensorQueuesTest.cc).
// Not thread-safe: the fusion service drains and fuses in one thread.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "core/Check.h"
#include "core/Expected.h"

namespace tessera {

enum class OverflowPolicy { kNewestWins, kBackPressure };
inline const char* ToString(OverflowPolicy p) { return p == OverflowPolicy::kNewestWins ? "newest-wins" : "back-pressure"; }

struct SensorQueuesOptions {
  // Back-pressure sensors: enough to keep a replay streaming between two drains
  // (8 encoded scans per sensor; their sizes: docs/fusion.md).
  int capacity_per_sensor = 8;
  // Newest-wins sensors: under overload each sensor is served once per round of
  // the round robin, so every queued sample adds a round of latency; 2 absorbs
  // the jitter of two scans arriving together without holding stale ones.
  int newest_wins_capacity = 2;
  Status validate() const {
    if (capacity_per_sensor < 1 || capacity_per_sensor > 4096)
      return MakeError(ErrorKind::kInvalidArgument, "capacity_per_sensor must be in 1..4096");
    if (newest_wins_capacity < 1 || newest_wins_capacity > capacity_per_sensor)
      return MakeError(ErrorKind::kInvalidArgument, "newest_wins_capacity must be in 1..capacity_per_sensor");
    return OkStatus();
  }
};

struct SensorQueueCounters {
  uint64_t pushed = 0;   // accepted into the queue
  uint64_t dropped = 0;  // oldest samples pushed out (newest wins) or discarded by remove()
  uint64_t popped = 0;   // handed to the fusing loop
  size_t depth = 0;
  size_t max_depth = 0;
  OverflowPolicy policy = OverflowPolicy::kBackPressure;
};

enum class PushOutcome { kQueued, kQueuedDroppedOldest };

template <class T>
class SensorQueues {
 public:
  struct Popped {
    std::string sensor_id;
    T sample;
  };

  explicit SensorQueues(SensorQueuesOptions options, OverflowPolicy default_policy = OverflowPolicy::kBackPressure)
      : options_(options), default_policy_(default_policy) {
    TESSERA_CHECK(options_.validate().ok());
  }

  // The bound of a sensor's queue under its policy.
  size_t capacity(OverflowPolicy p) const {
    return static_cast<size_t>(p == OverflowPolicy::kNewestWins ? options_.newest_wins_capacity
                                                               : options_.capacity_per_sensor);
  }
  // A sensor's policy; unknown sensors get the default and appear on first use.
  OverflowPolicy policy(const std::string& id) const {
    auto it = queues_.find(id);
    return it == queues_.end() ? default_policy_ : it->second.counters.policy;
  }
  void setPolicy(const std::string& id, OverflowPolicy p) { entry(id).counters.policy = p; }
  // How many samples the drain may take for this sensor now (back-pressure sensors).
  size_t room(const std::string& id) const {
    auto it = queues_.find(id);
    if (it == queues_.end()) return capacity(default_policy_);
    const size_t cap = capacity(it->second.counters.policy);
    return it->second.items.size() >= cap ? 0 : cap - it->second.items.size();
  }

  PushOutcome push(const std::string& id, T sample) {
    Entry& e = entry(id);
    PushOutcome out = PushOutcome::kQueued;
    // A loop: a sensor switched to newest-wins may hold more than its new bound.
    while (e.items.size() >= capacity(e.counters.policy)) {
      TESSERA_CHECK(e.counters.policy == OverflowPolicy::kNewestWins);
      e.items.pop_front();
      --total_depth_;
      ++e.counters.dropped;
      ++total_dropped_;
      out = PushOutcome::kQueuedDroppedOldest;
    }
    e.items.push_back(std::move(sample));
    ++total_depth_;
    ++e.counters.pushed;
    e.counters.depth = e.items.size();
    e.counters.max_depth = std::max(e.counters.max_depth, e.counters.depth);
    return out;
  }

  // The oldest sample of the next non-empty queue after the last one served
  // (sensor id order, wrapping), or nothing when every queue is empty.
  std::optional<Popped> popRoundRobin() {
    if (total_depth_ == 0) return std::nullopt;
    auto it = last_served_ ? queues_.upper_bound(*last_served_) : queues_.begin();
    for (size_t n = 0; n <= queues_.size(); ++n, ++it) {
      if (it == queues_.end()) it = queues_.begin();
      if (it->second.items.empty()) continue;
      Popped p{it->first, std::move(it->second.items.front())};
      it->second.items.pop_front();
      ++it->second.counters.popped;
      it->second.counters.depth = it->second.items.size();
      --total_depth_;
      last_served_ = it->first;
      return p;
    }
    TESSERA_CHECK(false);  // total_depth_ > 0 but every queue empty
    return std::nullopt;
  }

  // A sensor that left for good: its queued samples are discarded (counted as
  // dropped) and its queue freed. Its counters are returned for the record.
  SensorQueueCounters remove(const std::string& id) {
    auto it = queues_.find(id);
    if (it == queues_.end()) return {};
    SensorQueueCounters c = it->second.counters;
    c.dropped += it->second.items.size();
    total_dropped_ += it->second.items.size();
    total_depth_ -= it->second.items.size();
    if (last_served_ && *last_served_ == id) last_served_.reset();
    queues_.erase(it);
    return c;
  }

  size_t totalDepth() const { return total_depth_; }
  uint64_t totalDropped() const { return total_dropped_; }
  size_t sensorCount() const { return queues_.size(); }
  const SensorQueueCounters* counters(const std::string& id) const {
    auto it = queues_.find(id);
    return it == queues_.end() ? nullptr : &it->second.counters;
  }
  template <class F>
  void forEachSensor(F&& f) const {
    for (const auto& [id, e] : queues_) f(id, e.counters);
  }
  // Visits every queued sample (for memory accounting in tests and the service).
  template <class F>
  void forEachQueued(F&& f) const {
    for (const auto& [id, e] : queues_)
      for (const T& s : e.items) f(id, s);
  }

 private:
  struct Entry {
    std::deque<T> items;
    SensorQueueCounters counters;
  };
  Entry& entry(const std::string& id) {
    auto it = queues_.find(id);
    if (it != queues_.end()) return it->second;
    Entry& e = queues_[id];
    e.counters.policy = default_policy_;
    return e;
  }

  SensorQueuesOptions options_;
  OverflowPolicy default_policy_;
  std::map<std::string, Entry> queues_;
  std::optional<std::string> last_served_;
  size_t total_depth_ = 0;
  uint64_t total_dropped_ = 0;
};

}  // namespace tessera
