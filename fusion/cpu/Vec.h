#pragma once
// A direction or point in the field-of-view frame, and the two operations the warp's
// stages need of it.
#include <cmath>

namespace tessera::cpu {

struct Vec {
  double x, y;
};

// z of a x (px, py): > 0 where (px, py) lies counter-clockwise of a.
inline double Cross(const Vec& a, double px, double py) { return a.x * py - a.y * px; }
inline Vec Dir(double angle) { return {std::cos(angle), std::sin(angle)}; }

}  // namespace tessera::cpu
