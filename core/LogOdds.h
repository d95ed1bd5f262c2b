#pragma once
// Log-odds helpers (MODELS.md §1). Fusion sums log-ratios; probabilities only at
// the edges (tiles, ROS maps).
#include <algorithm>
#include <cmath>

namespace tessera {

inline double ProbabilityFromLogOdds(double l) { return 1.0 - 1.0 / (1.0 + std::exp(l)); }
inline double LogOddsFromProbability(double p) { return std::log(p / (1.0 - p)); }
inline float ClampLogOdds(float l, float limit) { return std::clamp(l, -limit, limit); }

}  // namespace tessera
