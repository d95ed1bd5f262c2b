#pragma once
// A sensor process's tessera/source_status writer (idl/SourceStatus.idl): what it took
// from its source and what became of it, written at most once a second and at
// finish, so that fusion, the gateway and DDS tools see a sensor's input side even
// when none of its readings becomes a model. Under DDS Security it writes in the
// sensor's own partition (dds/SensorIdentity.h), as its models do.
#include <chrono>
#include <memory>
#include <string>
#include <string_view>

#include "SourceStatus.h"
#include "core/Expected.h"
#include "dds/DdsContext.h"

namespace tessera {

// What a sensor's source is doing (SourceStatus.state).
enum class SourceState {
  kRunning,
  kFinished,  // the source ended: a replay read its last reading
  kStopped,   // asked to stop before its source ended
};
std::string_view ToString(SourceState state);

struct SourceStatusPublisherOptions {
  std::string sensor_id;
  std::string source;       // "sim", "log", "ros2", "tum", "nyu"
  std::string pose_source;  // "tf", "odom", "fixed", "recorded"
  double period_s = 1.0;    // at most one sample per period (publishIfDue)
};

class SourceStatusPublisher {
 public:
  static Expected<std::unique_ptr<SourceStatusPublisher>> Create(DdsContext& ctx,
                                                                 const SourceStatusPublisherOptions& options);
  // Writes `stat` (state running) when period_s has passed since the last write
  // (steady clock).
  void publishIfDue(const msg::SourceStat& stat);
  // Writes `stat` now: at the end of a run, the final counts and how it ended.
  void publish(const msg::SourceStat& stat, SourceState state = SourceState::kRunning);

 private:
  SourceStatusPublisher(SourceStatusPublisherOptions options, dds::DataWriter* writer)
      : o_(std::move(options)), writer_(writer) {}
  SourceStatusPublisherOptions o_;
  dds::DataWriter* writer_;
  std::chrono::steady_clock::time_point last_{};
  msg::SourceStatus msg_;
};

}  // namespace tessera
