#pragma once
// atan2 at a fraction of glibc's cost (about 50 ns a call on the CI machine, which
// dominated the warp). Range reduction to |a| <= tan(pi/12) and a Taylor series to
// a^11: truncation error <= tan(pi/12)^13 / 13 < 3e-9 rad, i.e. 1/3,000,000 of a
// 0.5° beam, so beam assignment differs from std::atan2 only for points within
// 3e-9 rad of a beam boundary. tests/core/FastAtan2Test.cc measures the bound.
#include <cmath>

namespace tessera {

inline double FastAtan2(double y, double x) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTan15 = 0.26794919243112270;  // tan(pi/12)
  constexpr double kInvSqrt3 = 0.57735026918962576;
  const double ax = std::abs(x), ay = std::abs(y);
  const bool swap = ay > ax;
  const double mx = swap ? ay : ax;
  if (mx == 0.0) return std::atan2(y, x);  // both zero: keep the signed-zero conventions
  double a = (swap ? ax : ay) / mx;  // in [0, 1]
  double offset = 0.0;
  if (a > kTan15) {  // atan(a) = pi/6 + atan((a - 1/sqrt3) / (1 + a/sqrt3))
    a = (a - kInvSqrt3) / (1.0 + a * kInvSqrt3);
    offset = kPi / 6;
  }
  const double a2 = a * a;
  double r = a * (1.0 + a2 * (-1.0 / 3 + a2 * (1.0 / 5 + a2 * (-1.0 / 7 + a2 * (1.0 / 9 + a2 * (-1.0 / 11))))));
  r += offset;
  if (swap) r = kPi / 2 - r;
  if (x < 0) r = kPi - r;
  return y < 0 ? -r : r;
}

}  // namespace tessera
