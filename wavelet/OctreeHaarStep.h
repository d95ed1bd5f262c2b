#pragma once
// One step of the unnormalised 3D non-standard Haar transform, in double (the layout
// is documented in wavelet/WaveletOctree.h). Child q = qx + 2 qy + 4 qz, 1 meaning the
// upper half along that axis. Detail m (1..7, stored at d[m - 1]) is the wavelet whose
// sign on child q is (-1)^popcount(m & q): d[0] x, d[1] y, d[2] xy, d[3] z, d[4] xz,
// d[5] yz, d[6] xyz. Header-only: these run once per touched node and must inline.
#include <bit>

namespace tessera::haar3 {

// v[m] <- sum over q of (-1)^popcount(m & q) v[q] (the Walsh-Hadamard butterfly). It is
// its own inverse up to a factor 8, so one routine serves both directions, and its
// pairwise sums turn eight equal inputs into exactly 8v and exact zeros.
inline void Butterfly(double v[8]) {
  for (int b = 1; b < 8; b <<= 1)
    for (int i = 0; i < 8; ++i)
      if (!(i & b)) {
        const double lo = v[i], hi = v[i | b];
        v[i] = lo + hi;
        v[i | b] = lo - hi;
      }
}

// Eight children's values to their mean s and the seven details.
inline void Forward(const double c[8], double& s, double d[7]) {
  double v[8];
  for (int q = 0; q < 8; ++q) v[q] = c[q];
  Butterfly(v);
  s = v[0] * 0.125;
  for (int m = 1; m < 8; ++m) d[m - 1] = v[m] * 0.125;
}

// The mean and stored details back to the eight children's values.
inline void Inverse(double s, const float d[7], double c[8]) {
  c[0] = s;
  for (int m = 1; m < 8; ++m) c[m] = d[m - 1];
  Butterfly(c);
}

// The value of child q alone (one path step of a point read).
inline double ChildOf(double s, const float d[7], int q) {
  double v = s;
  for (int m = 1; m < 8; ++m) v += (std::popcount(static_cast<unsigned>(m & q)) & 1) ? -double{d[m - 1]} : double{d[m - 1]};
  return v;
}

inline bool IsZero(const float d[7]) {
  for (int k = 0; k < 7; ++k)
    if (d[k] != 0.0f) return false;
  return true;
}

}  // namespace tessera::haar3
