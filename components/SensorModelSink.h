#pragma once
// Where a sensor process's models go: the seam between the sensor loops (laser and
// depth sources, pure) and the DDS writer (dds/SensorModelPublisher.h), so that the
// loops run without DDS in a test.
#include <chrono>
#include <cstdint>

#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

class SensorModelSink {
 public:
  virtual ~SensorModelSink() = default;
  // Stamps (sensor id, sequence, wall clock), encodes and writes one sample. An error
  // means the sample could not be encoded and was not written; a write the sink
  // could not complete (dropped or given up at shutdown) is not an error, only
  // counted in writeFailures().
  virtual Status publish(SensorModelSample sample) = 0;
  // Waits until t or a stop, keeping the sensor alive for fusion meanwhile.
  virtual void sleepUntil(std::chrono::steady_clock::time_point t) = 0;
  virtual uint64_t published() const = 0;
  virtual uint64_t writeFailures() const = 0;
};

}  // namespace tessera
