#pragma once
// The order statistics the benchmark reports use. Each report keeps the one it has
// always used, so its figures stay comparable with earlier runs.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace tessera {

// Nearest-rank percentile, q in (0, 1]; 0 for no samples.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(k, 1, v.size()) - 1];
}

// The middle sample, the upper one of an even count; 0 for no samples.
inline double UpperMedian(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The median, the mean of the two middle samples of an even count; 0 for no samples.
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace tessera
