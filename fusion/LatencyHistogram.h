#pragma once
// Latency percentiles in fixed memory: log-spaced bins from 10 us to 100 s, 50 per
// decade, so a percentile is exact to within one bin (a factor 10^(1/50), 4.7%).
// Values below the first bin count in it, above the last in the last.
#include <array>
#include <cstdint>

namespace tessera {

class LatencyHistogram {
 public:
  static constexpr int kBinsPerDecade = 50;
  static constexpr double kMinMs = 0.01;
  static constexpr int kDecades = 7;  // 0.01 ms .. 100,000 ms
  static constexpr int kBins = kBinsPerDecade * kDecades;

  void add(double latency_ms);
  uint64_t count() const { return count_; }
  // The upper edge of the bin holding the q-quantile (q in [0, 1]); 0 when empty.
  double quantileMs(double q) const;
  void clear() { *this = LatencyHistogram(); }

 private:
  std::array<uint64_t, kBins> bins_{};
  uint64_t count_ = 0;
};

}  // namespace tessera
