#include "components/CarmenNoReturnSentinel.h"

#include <algorithm>
#include <cmath>

namespace tessera {

void CarmenNoReturnSentinel::addScan(const std::vector<double>& ranges_m) {
  // This scan's largest reading and its largest reading below that.
  std::optional<double> top, second;
  for (double r : ranges_m) {
    if (!top || r > *top) {
      if (top) second = top;
      top = r;
    } else if (r < *top && (!second || r > *second)) {
      second = r;
    }
  }
  ++scans_;
  if (!top) return;
  auto raise = [](std::optional<double>& v, std::optional<double> by) {
    if (by && (!v || *by > *v)) v = by;
  };
  if (!largest_ || *top > *largest_) {
    raise(second, largest_);
    largest_ = top;
    scans_with_largest_ = 1;
    below_largest_ = second;
  } else if (*top == *largest_) {
    ++scans_with_largest_;
    raise(below_largest_, second);
  } else {
    raise(below_largest_, top);
  }
}

std::optional<double> CarmenNoReturnSentinel::decide(bool (*is_known_code)(double)) const {
  if (!largest_ || !(*largest_ > 0.0) || is_known_code(*largest_)) return std::nullopt;
  const auto fraction = static_cast<int64_t>(std::ceil(kCarmenSentinelMinScanFraction * static_cast<double>(scans_)));
  const int64_t many = std::max(kCarmenSentinelMinScans, fraction);
  if (scans_with_largest_ < many) return std::nullopt;
  // Above every other reading: a window with no other reading has nothing to be above.
  if (!below_largest_ || *largest_ - *below_largest_ < kCarmenSentinelMinGapM) return std::nullopt;
  return largest_;
}

}  // namespace tessera
