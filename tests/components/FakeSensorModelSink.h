#pragma once
// A SensorModelSink that keeps what it is given, for the sensor loops' tests: no DDS.
#include <chrono>
#include <vector>

#include "components/SensorModelSink.h"

namespace tessera {

class FakeSensorModelSink final : public SensorModelSink {
 public:
  Status publish(SensorModelSample sample) override {
    if (fail_next_ > 0) {
      --fail_next_;
      return MakeError(ErrorKind::kInvalidArgument, "cannot encode");
    }
    sample.sequence = samples.size() + 1;
    samples.push_back(std::move(sample));
    return OkStatus();
  }
  void sleepUntil(std::chrono::steady_clock::time_point t) override {
    ++sleeps;
    last_wake = t;
  }
  uint64_t published() const override { return samples.size(); }
  uint64_t writeFailures() const override { return 0; }
  void failNext(int n) { fail_next_ = n; }

  std::vector<SensorModelSample> samples;
  int sleeps = 0;
  std::chrono::steady_clock::time_point last_wake;

 private:
  int fail_next_ = 0;
};

}  // namespace tessera
