#include "fusion/LatencyHistogram.h"

#include <algorithm>
#include <cmath>

namespace tessera {

void LatencyHistogram::add(double latency_ms) {
  int bin = 0;
  if (latency_ms > kMinMs) bin = static_cast<int>(std::floor(std::log10(latency_ms / kMinMs) * kBinsPerDecade));
  if (!(bin >= 0)) bin = 0;  // NaN lands in the first bin rather than nowhere
  ++bins_[static_cast<size_t>(std::min(bin, kBins - 1))];
  size_t bucket = 0;  // NaN and negative values in the first, as for the bins
  while (bucket < kBucketBoundsMs.size() && latency_ms > kBucketBoundsMs[bucket]) ++bucket;
  ++buckets_[bucket];
  if (std::isfinite(latency_ms)) sum_ms_ += latency_ms;
  ++count_;
}

std::array<uint64_t, LatencyHistogram::kBucketBoundsMs.size() + 1> LatencyHistogram::cumulativeBuckets() const {
  std::array<uint64_t, kBucketBoundsMs.size() + 1> c{};
  uint64_t sum = 0;
  for (size_t i = 0; i < buckets_.size(); ++i) c[i] = sum += buckets_[i];
  return c;
}

double LatencyHistogram::quantileMs(double q) const {
  if (count_ == 0) return 0.0;
  const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * count_)));
  uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[static_cast<size_t>(b)];
    if (seen >= rank) return kMinMs * std::pow(10.0, static_cast<double>(b + 1) / kBinsPerDecade);
  }
  return kMinMs * std::pow(10.0, kDecades);
}

}  // namespace tessera
