#pragma once
// Prometheus text exposition (format 0.0.4) for the gateway (pure, thread-safe
// histogram; no client library: Debian 12 has no prometheus-cpp).
//
// PrometheusText writes one metric family at a time, "# HELP" and "# TYPE" first,
// then `name{label="value",...} number` lines; label values are escaped (\\, \",
// \n) as the format requires.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace tessera {

// Request latency in seconds with fixed upper bounds (le), cumulative on output.
class LatencyHistogram {
 public:
  static constexpr std::array<double, 12> kBoundsS = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                      0.05,   0.1,   0.25,   0.5,   1.0,  2.5};
  void observe(double seconds);
  struct Snapshot {
    std::array<uint64_t, kBoundsS.size() + 1> buckets{};  // per bucket (not cumulative); last: +Inf
    uint64_t count = 0;
    double sum_s = 0;
  };
  Snapshot snapshot() const;

 private:
  std::array<std::atomic<uint64_t>, kBoundsS.size() + 1> buckets_{};
  std::atomic<uint64_t> sum_ns_{0};
};

using PromLabels = std::vector<std::pair<std::string, std::string>>;

class PrometheusText {
 public:
  // type: "counter", "gauge" or "histogram".
  void family(const std::string& name, const std::string& type, const std::string& help);
  void sample(const std::string& name, double value, const PromLabels& labels = {});
  void histogram(const std::string& name, const LatencyHistogram::Snapshot& s);
  // A histogram counted elsewhere (fusion's, from its status): finite upper bounds
  // (le, ascending), cumulative counts (one per bound, then +Inf), sum and count.
  // Writes nothing and returns false when the counts do not fit the bounds.
  bool histogram(const std::string& name, const std::vector<double>& bounds, const std::vector<uint64_t>& cumulative,
                 double sum, uint64_t count, const PromLabels& labels = {});
  const std::string& text() const { return out_; }

 private:
  std::string out_;
};

}  // namespace tessera
