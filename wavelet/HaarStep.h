#pragma once
// One step of the unnormalised 2D non-standard Haar transform, in double (the layout
// is documented in wavelet/WaveletMap.h). Children: 0 = (lower x, lower y), 1 = (upper
// x, lower y), 2 = (lower x, upper y), 3 = both upper. Header-only: these run once per
// touched node and must inline.

namespace tessera::haar {

// Four children's values to their mean s and the three details (dx, dy, dxy).
inline void Forward(const double c[4], double& s, double d[3]) {
  // Pairwise sums: four equal inputs give exactly that value and exactly zero details.
  const double a = c[0] + c[1], b = c[2] + c[3], e = c[0] - c[1], f = c[2] - c[3];
  s = (a + b) * 0.25;
  d[0] = (e + f) * 0.25;  // dx: lower-x minus upper-x
  d[1] = (a - b) * 0.25;  // dy: lower-y minus upper-y
  d[2] = (e - f) * 0.25;  // dxy
}

// The mean and stored details back to the four children's values.
inline void Inverse(double s, const float d[3], double c[4]) {
  const double dx = d[0], dy = d[1], dxy = d[2];
  c[0] = s + dx + dy + dxy;
  c[1] = s - dx + dy - dxy;
  c[2] = s + dx - dy - dxy;
  c[3] = s - dx - dy + dxy;
}

// The value of child q alone (one path step of a point read).
inline double ChildOf(double s, const float d[3], int q) {
  const double sx = (q & 1) ? -1.0 : 1.0, sy = (q & 2) ? -1.0 : 1.0;
  return s + sx * d[0] + sy * d[1] + sx * sy * d[2];
}

inline bool IsZero(const float d[3]) { return d[0] == 0.0f && d[1] == 0.0f && d[2] == 0.0f; }

}  // namespace tessera::haar
