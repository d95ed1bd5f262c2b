#pragma once
// The tessera/sensor_model writer of one sensor process (laser, depth): waits for a
// fusion process at start, stamps and encodes each sample, writes it under the
// sensor's write policy, and keeps the sensor's liveliness asserted while it waits.
// Every line it prints starts "tessera <role> <sensor_id>: ".
#include <chrono>
#include <cstdint>
#include <memory>
#include <stop_token>
#include <string>

#include "SensorModel.h"
#include "components/SensorModelSink.h"
#include "core/Expected.h"
#include "dds/DdsContext.h"
#include "dds/SensorModelCodec.h"

namespace tessera {

// Live sensors drop (and count) a model fusion cannot take in time: a stale scan is
// worth less than the next one. A log replayed fast retries: every scan gets in.
enum class WritePolicy { kDropOnTimeout, kRetryUntilWritten };

// Which clock a sample's stamp_ns is on.
enum class ModelStamp {
  kAtPublication,  // the sensor process's wall clock when it writes (replays, the simulator)
  kFromReading,    // the sample's own stamp_ns, as the source set it (a ROS 2 header stamp:
                   // the time the robot's pose was looked up at)
};

struct SensorModelPublisherOptions {
  std::string role;       // "laser", "depth"
  std::string sensor_id;  // the DDS key
  std::string reading = "scan";  // what one sample is called in the lines ("scan", "frame")
  // The vehicle the sensor rides on (core/VehicleName.h), in the writer's USER_DATA;
  // empty: none (the writer has no user data, as before vehicles had names).
  std::string vehicle;
  WritePolicy policy = WritePolicy::kDropOnTimeout;
  ModelStamp stamp = ModelStamp::kAtPublication;
  double wait_match_s = 30.0;  // how long to wait for a fusion process before publishing
  // How many fusion readers the wait is for (>= 1): a sharded fusion's shard count, so
  // that every shard gets the first models (a volatile reader matched after a write
  // never receives it). Fewer within wait_match_s: published anyway, and said.
  uint32_t wait_match_count = 1;
  SensorModelCodecOptions codec;
};

class SensorModelPublisher final : public SensorModelSink {
 public:
  // Creates the writer on ctx, waits up to wait_match_s for wait_match_count fusion
  // readers (and says whether they matched), then lets discovery settle on the reader's side.
  // A stop ends the wait. (A sensor process waits through dds/SensorConnection.h,
  // which also replaces a participant whose authentication went nowhere.)
  static Expected<std::unique_ptr<SensorModelPublisher>> Create(DdsContext& ctx,
                                                                const SensorModelPublisherOptions& options,
                                                                std::stop_token stop);
  // Create's steps, for a caller that waits in parts: the writer alone (no wait,
  // nothing printed); the wait, up to timeout_s or a stop (whether wait_match_count
  // fusion readers matched); and, once, the line that says whether they matched within wait_match_s
  // and the settling pause (neither after a stop).
  static Expected<std::unique_ptr<SensorModelPublisher>> Open(DdsContext& ctx, const SensorModelPublisherOptions& options,
                                                              std::stop_token stop);
  bool waitForReader(double timeout_s);
  void reportStart(bool matched);

  Status publish(SensorModelSample sample) override;
  // Sleeps until t or a stop, asserting liveliness every 250 ms meanwhile.
  void sleepUntil(std::chrono::steady_clock::time_point t) override;
  uint64_t published() const override { return published_; }
  uint64_t writeFailures() const override { return write_failures_; }
  // Lets reliable delivery finish before the participant goes away (bounded: fusion
  // may be gone; 1 s after a stop, 5 s otherwise).
  void finish();
  dds::DataWriter& writer() { return *writer_; }

 private:
  SensorModelPublisher(const SensorModelPublisherOptions& options, dds::DataWriter* writer, std::stop_token stop)
      : o_(options), writer_(writer), stop_(std::move(stop)) {}
  void waitForFusion();

  SensorModelPublisherOptions o_;
  dds::DataWriter* writer_;
  std::stop_token stop_;
  msg::SensorModel msg_;
  uint64_t sequence_ = 0;
  uint64_t published_ = 0;
  uint64_t write_failures_ = 0;
  uint64_t blocked_readings_ = 0;  // lossless replay: readings whose first write blocked
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace tessera
