#pragma once
// Events per second over a sliding window, for per-sensor and total rates. Fixed
// buckets: O(1) per event and fixed memory. The rate is the count in the last
// `bucket_count` buckets (the current, partial one included) divided by the
// window, so it lags a step change by up to one window and reads low by at most
// one bucket's share while the current bucket fills. Time is passed in (pure,
// deterministic tests).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/Expected.h"

namespace tessera {

struct RateMeterOptions {
  double window_s = 2.0;  // 20 samples of a 10 Hz sensor: +-0.5 Hz from where the edges fall
  int bucket_count = 20;
  Status validate() const;
};

class RateMeter {
 public:
  explicit RateMeter(RateMeterOptions options = {});
  void add(int64_t now_ns, uint64_t count = 1);
  double ratePerSecond(int64_t now_ns) const;
  uint64_t total() const { return total_; }

 private:
  int64_t bucketOf(int64_t now_ns) const;
  void advance(int64_t bucket);
  size_t slot(int64_t bucket) const;
  RateMeterOptions options_;
  int64_t bucket_ns_;
  std::vector<uint64_t> counts_;
  int64_t newest_bucket_ = INT64_MIN;  // absolute bucket number of counts_'s newest slot
  uint64_t total_ = 0;
};

}  // namespace tessera
