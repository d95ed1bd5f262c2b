#pragma once
// Log-odds helpers (docs/models.md §1). Fusion sums log-ratios; probabilities only at
// the edges (tiles, ROS maps).
#include <algorithm>
#include <cmath>

namespace tessera {

inline double ProbabilityFromLogOdds(double l) { return 1.0 - 1.0 / (1.0 + std::exp(l)); }
inline double LogOddsFromProbability(double p) { return std::log(p / (1.0 - p)); }
inline float ClampLogOdds(float l, float limit) { return std::clamp(l, -limit, limit); }

// ln(e^a + e^b) without overflow or underflow; -inf is the log of 0 (the sensor
// models work in log space because u^k underflows).
inline double LogAdd(double a, double b) {
  if (a == -INFINITY) return b;
  if (b == -INFINITY) return a;
  const double m = std::max(a, b);
  return m + std::log1p(std::exp(-std::abs(a - b)));
}
inline double LogOrNegInf(double x) { return x > 0.0 ? std::log(x) : -INFINITY; }

}  // namespace tessera
