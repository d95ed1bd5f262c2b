#pragma once
// Latency percentiles in fixed memory: log-spaced bins from 10 us to 100 s, 50 per
// decade, so a percentile is exact to within one bin (a factor 10^(1/50), 4.7%).
// Values below the first bin count in it, above the last in the last.
//
// Beside the bins, exact counts at a few fixed bounds and the sum, for a Prometheus
// histogram (the gateway's tessera_fusion_*_seconds): the log bins' edges do not
// fall on round bounds, and a sum cannot be read back from bins.
#include <array>
#include <cstdint>

namespace tessera {

class LatencyHistogram {
 public:
  static constexpr int kBinsPerDecade = 50;
  static constexpr double kMinMs = 0.01;
  static constexpr int kDecades = 7;  // 0.01 ms .. 100,000 ms
  static constexpr int kBins = kBinsPerDecade * kDecades;

  // The Prometheus buckets' finite upper bounds (le), ms; +Inf follows.
  static constexpr std::array<double, 10> kBucketBoundsMs = {1, 2, 5, 10, 20, 50, 100, 200, 500, 1000};

  void add(double latency_ms);
  uint64_t count() const { return count_; }
  // Samples <= each of kBucketBoundsMs, then all of them (+Inf): cumulative.
  std::array<uint64_t, kBucketBoundsMs.size() + 1> cumulativeBuckets() const;
  // The sum of the finite values added (ms); a NaN adds nothing to it.
  double sumMs() const { return sum_ms_; }
  // The upper edge of the bin holding the q-quantile (q in [0, 1]); 0 when empty.
  double quantileMs(double q) const;
  void clear() { *this = LatencyHistogram(); }

 private:
  std::array<uint64_t, kBins> bins_{};
  std::array<uint64_t, kBucketBoundsMs.size() + 1> buckets_{};  // per bucket, not cumulative
  double sum_ms_ = 0.0;
  uint64_t count_ = 0;
};

}  // namespace tessera
