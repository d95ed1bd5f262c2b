#include "fusion/RateMeter.h"

#include <cmath>

#include "core/Check.h"

namespace tessera {

Status RateMeterOptions::validate() const {
  if (!(window_s > 0.0 && window_s <= 3600.0)) return MakeError(ErrorKind::kInvalidArgument, "window_s must be in (0, 3600]");
  if (bucket_count < 1 || bucket_count > 10000) return MakeError(ErrorKind::kInvalidArgument, "bucket_count must be in 1..10000");
  return OkStatus();
}

RateMeter::RateMeter(RateMeterOptions options)
    : options_(options),
      bucket_ns_(std::max<int64_t>(1, std::llround(options.window_s * 1e9 / options.bucket_count))),
      counts_(static_cast<size_t>(options.bucket_count), 0) {
  TESSERA_CHECK(options_.validate().ok());
}

int64_t RateMeter::bucketOf(int64_t now_ns) const {
  return now_ns >= 0 ? now_ns / bucket_ns_ : -((-now_ns + bucket_ns_ - 1) / bucket_ns_);
}

size_t RateMeter::slot(int64_t bucket) const {
  const int64_t n = static_cast<int64_t>(counts_.size());
  return static_cast<size_t>(((bucket % n) + n) % n);
}

void RateMeter::advance(int64_t bucket) {
  if (newest_bucket_ == INT64_MIN || bucket - newest_bucket_ >= static_cast<int64_t>(counts_.size())) {
    std::fill(counts_.begin(), counts_.end(), 0);
  } else {
    for (int64_t b = newest_bucket_ + 1; b <= bucket; ++b) counts_[slot(b)] = 0;
  }
  newest_bucket_ = bucket;
}

void RateMeter::add(int64_t now_ns, uint64_t count) {
  const int64_t b = bucketOf(now_ns);
  if (newest_bucket_ == INT64_MIN || b > newest_bucket_) advance(b);
  total_ += count;
  // An event older than the window (clock stepped back) counts in the total only.
  if (newest_bucket_ - b >= static_cast<int64_t>(counts_.size())) return;
  counts_[slot(b)] += count;
}

double RateMeter::ratePerSecond(int64_t now_ns) const {
  if (newest_bucket_ == INT64_MIN) return 0.0;
  const int64_t b = bucketOf(now_ns);
  const int64_t n = static_cast<int64_t>(counts_.size());
  uint64_t sum = 0;
  // Buckets in (b - n, b] that the ring still holds.
  for (int64_t k = std::max(b - n + 1, newest_bucket_ - n + 1); k <= std::min(b, newest_bucket_); ++k)
    sum += counts_[slot(k)];
  return static_cast<double>(sum) / options_.window_s;
}

}  // namespace tessera
