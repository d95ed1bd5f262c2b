#pragma once
// Fixtures shared by the warp tests: the one-beam wedge, patches and their comparison,
// a synthetic SICK LMS-291 scan with 001's piecewise-constant Dirac values, and the
// real log the error checks replay. Header-only, no library.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/PolarModel.h"
#include "fusion/WarpBackend.h"

namespace tessera::testing {

// The MIT CSAIL log (SICK LMS-291, 361 beams) under TESSERA_DATA_DIR; a test that
// needs it skips when it is missing.
inline std::string CsailLogPath() { return std::string(TESSERA_DATA_DIR) + "/mit-csail/csail-corrected.log.gz"; }

// One beam along the sensor's x axis with a 90° footprint (±45°), radial cells of
// `radial_cell_m`, values given per radial cell.
inline PolarModel Wedge(const std::vector<float>& values, double radial_cell_m) {
  PolarModel m({0.0, 0.0, 1, M_PI / 2}, {0.0, radial_cell_m, static_cast<int>(values.size())});
  for (size_t i = 0; i < values.size(); ++i) m.at(0, static_cast<int>(i)) = values[i];
  return m;
}
// The same with the uniform value v out to range_m: every cell wholly inside the
// footprint must get v.
inline PolarModel Wedge(float v, double range_m, double radial_cell_m) {
  const int n = static_cast<int>(std::lround(range_m / radial_cell_m));
  PolarModel m({0.0, 0.0, 1, M_PI / 2}, {0.0, radial_cell_m, n});
  for (int i = 0; i < n; ++i) m.at(0, i) = v;
  return m;
}

// 001's values: l_emp before the hit, l_occ at it, 0 behind.
constexpr float kEmp = -5.46f;
constexpr float kOcc = 16.97f;

// 361 beams over 180°, 0.5° apart, 5 cm radial cells out to 20 m, of a room
// [-6, 9] x [-4, 7] m around the sensor with a round pillar of radius 0.5 m at (3, 1)
// and an open doorway (no return: the beam stays 0) in the far wall. Deterministic;
// geometry in the sensor frame.
inline PolarModel SyntheticScan() {
  const BeamGeometry beams{-M_PI / 2, M_PI / 360, 361, M_PI / 360};
  const RadialGeometry radial{0.0, 0.05, 400};
  PolarModel m(beams, radial);
  for (int b = 0; b < beams.beam_count; ++b) {
    const double a = beams.angleOf(b), c = std::cos(a), s = std::sin(a);
    double range = 1e9;
    if (c > 1e-12) range = std::min(range, 9.0 / c);
    if (c < -1e-12) range = std::min(range, -6.0 / c);
    if (s > 1e-12) range = std::min(range, 7.0 / s);
    if (s < -1e-12) range = std::min(range, -4.0 / s);
    // Pillar: |t (c, s) - (3, 1)| = 0.5.
    const double pb = 3.0 * c + 1.0 * s, pc = 9.0 + 1.0 - 0.25, disc = pb * pb - pc;
    if (disc >= 0.0 && pb - std::sqrt(disc) > 0.0) range = std::min(range, pb - std::sqrt(disc));
    const bool doorway = c > 0.0 && std::abs(9.0 * s / c - (-2.0)) < 0.6;  // x = 9, y in [-2.6, -1.4]
    const int hit = static_cast<int>(std::ceil(range / radial.cell_m)) - 1;
    if (doorway || hit >= radial.cell_count) continue;
    for (int i = 0; i < hit; ++i) m.at(b, i) = kEmp;
    m.at(b, hit) = kOcc;
  }
  return m;
}

// A full-turn scanner: 360 beams 1° apart from 0.2 m, beam b empty to a hit at cell
// 99 - b % 37 (beams of different lengths side by side).
inline PolarModel FullTurnScanner() {
  PolarModel full({-M_PI, M_PI / 180, 360, M_PI / 180}, {0.2, 0.05, 120});
  for (int b = 0; b < 360; ++b)
    for (int i = 0; i < 100 - b % 37; ++i) full.at(b, i) = i == 99 - b % 37 ? 2.5f : -0.75f;
  return full;
}

// A one-beam sonar of 0.3 rad aperture, empty to a hit at 3 m.
inline PolarModel OneBeamSonar() {
  PolarModel sonar({0.0, 0.0, 1, 0.3}, {0.0, 0.05, 80});
  for (int i = 0; i < 60; ++i) sonar.at(0, i) = i == 59 ? 1.5f : -0.5f;
  return sonar;
}

struct Diff {
  double mean = 0.0;  // mean |a - b| over the patch
  double max = 0.0;
};

inline Diff Compare(const GridPatch& a, const GridPatch& b) {
  EXPECT_EQ(a.values.size(), b.values.size());
  Diff d;
  const size_t n = std::min(a.values.size(), b.values.size());
  for (size_t i = 0; i < n; ++i) {
    const double e = std::abs(static_cast<double>(a.values[i]) - b.values[i]);
    d.mean += e;
    d.max = std::max(d.max, e);
  }
  if (n > 0) d.mean /= static_cast<double>(n);
  return d;
}

inline GridPatch Patch(int64_t min_x, int64_t min_y, int64_t max_x, int64_t max_y, double cell_m) {
  GridPatch p;
  p.reset({min_x, min_y, max_x, max_y}, cell_m);
  return p;
}

}  // namespace tessera::testing
