#pragma once
// A laser process's per-scan work, whatever the source (sim, CARMEN log, ROS 2):
// the scan's model (components/LaserModelBuilder.h) into the sink, counted. A scan
// whose model cannot be built or encoded is reported on stderr and dropped.
#include <cstdint>
#include <string>

#include "components/LaserModelBuilder.h"
#include "components/LaserScan.h"
#include "components/SensorModelSink.h"

namespace tessera {

struct LaserCounters {
  uint64_t published = 0, scans_rejected = 0, beams_invalid = 0, beams_no_return = 0, write_failures = 0;
  // Returns beyond what the model represents, made no return (LaserModelBuilder::build).
  uint64_t beams_beyond_model = 0;
};

class LaserPipeline {
 public:
  LaserPipeline(std::string sensor_id, LaserModelBuilder builder, SensorModelSink& sink)
      : sensor_id_(std::move(sensor_id)), builder_(std::move(builder)), sink_(sink) {}
  void publish(const LaserScan& scan);
  // Waits until t or a stop, keeping the sensor alive (SensorModelSink::sleepUntil).
  void sleepUntil(std::chrono::steady_clock::time_point t) { sink_.sleepUntil(t); }
  uint64_t published() const { return sink_.published(); }
  LaserCounters counters() const;
  const std::string& sensorId() const { return sensor_id_; }

 private:
  std::string sensor_id_;
  LaserModelBuilder builder_;
  SensorModelSink& sink_;
  LaserCounters c_;  // published and write_failures come from the sink
};

}  // namespace tessera
