#pragma once
// Which sensors are stale. Pure: the fusion service feeds it what DDS reports
// (samples with their writer, writer liveliness changes, instances left with no
// writer) and asks with the current time.
//
// A sensor is stale when
//  - every DDS writer it has used lost its liveliness (the writers assert it
//    MANUAL_BY_TOPIC with a 1 s lease, dds/DdsContext.cc: a killed process is
//    noticed within about 1 s), or its instance has no writer left; or
//  - it has been silent: no sample for max(silence_stale_s, silence_periods x its
//    mean sample interval) while nothing of it waits in fusion's queue (a replay
//    throttled by back-pressure is not silent: its samples wait), and, where DDS
//    delivers only the models that can touch a fusion shard's region, its own
//    status has not said it published for progress_stale_s (onProgress): a
//    vehicle driving elsewhere is not silent either.
// A sample from a new writer (a restarted process) makes the sensor live again, and
// so does the next sample of a writer that regained its liveliness.
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/Expected.h"

namespace tessera {

// A DDS writer's identity (its 16-byte publication handle), opaque here.
using WriterKey = std::array<uint8_t, 16>;

struct SensorHealthOptions {
  double silence_stale_s = 1.0;  // stale within about 2 s of the cause (docs/fusion.md), above a 10 Hz sensor's jitter
  double silence_periods = 3.0;  // slow sensors (1 Hz) get 3 s: three missed scans
  // A sensor's tessera/source_status comes once a second: two and a half periods
  // ride out one lost or late status without calling the sensor silent.
  double progress_stale_s = 2.5;
  Status validate() const;
};

enum class StaleReason { kNone, kLivelinessLost, kSilent };
const char* ToString(StaleReason r);

class SensorHealth {
 public:
  explicit SensorHealth(SensorHealthOptions options = {});

  void onSample(const std::string& sensor, const WriterKey& writer, int64_t now_ns);
  // The sensor has samples waiting in fusion (not silent, even if none arrived).
  void onBacklog(const std::string& sensor, int64_t now_ns);
  // The sensor's own status says it published models since its last status
  // (tessera/source_status), though none reached this process: they were filtered
  // out for another shard. Known sensors only: one that never delivered a model
  // here stays silent.
  void onProgress(const std::string& sensor, int64_t now_ns);
  // A writer's liveliness changed; it may not have sent a sample yet.
  void onLiveliness(const WriterKey& writer, bool alive);
  // The sensor's DDS instance has no live writer left (NOT_ALIVE_NO_WRITERS or
  // disposed), until its next sample.
  void onInstanceNotAlive(const std::string& sensor);

  StaleReason staleReason(const std::string& sensor, int64_t now_ns) const;
  bool stale(const std::string& sensor, int64_t now_ns) const { return staleReason(sensor, now_ns) != StaleReason::kNone; }
  // Some writer of the sensor is alive as far as DDS has said.
  bool alive(const std::string& sensor) const;
  std::vector<std::string> sensors() const;

 private:
  struct Sensor {
    std::vector<WriterKey> writers;
    int64_t last_sample_ns = 0;
    int64_t last_backlog_ns = 0;
    int64_t last_progress_ns = 0;  // 0: never
    double mean_interval_s = 0.0;  // exponential average of sample intervals
    uint64_t samples = 0;
    bool instance_not_alive = false;  // its DDS instance's last state: no live writer
  };
  bool writerAlive(const WriterKey& w) const;
  SensorHealthOptions options_;
  std::map<std::string, Sensor> sensors_;
  std::map<WriterKey, bool> writer_alive_;
};

}  // namespace tessera
