#pragma once
// Test helpers shared by the wavelet map's tests: a dense reference map, a reference
// polar-model evaluation written independently of the library, and random inputs.
// Header-only, no library of its own.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "core/PolarModel.h"
#include "core/Pose2.h"
#include "wavelet/WaveletMap.h"

namespace tessera::testing {

// Tolerance for comparing the tree with a dense float reference. Coefficients are
// stored as float and every update re-rounds the details of the nodes it touches, so a
// cell carries a few ulps (ulp(7) = 4.8e-7) of rounding; 1e-5 stays well above that
// while still catching any real error (the smallest update here is 0.125).
constexpr float kTol = 1e-5f;

// A dense reference: unknown cells are absent from the map.
struct Dense {
  std::map<std::pair<int64_t, int64_t>, float> v;
  float get(int64_t x, int64_t y) const {
    auto it = v.find({x, y});
    return it == v.end() ? 0.0f : it->second;
  }
  bool has(int64_t x, int64_t y) const { return v.count({x, y}) != 0; }
};

inline void ExpectMatches(const WaveletMap& m, const Dense& d, const CellBounds& b, float tol = kTol) {
  int bad = 0;
  for (int64_t y = b.min_y; y < b.max_y; ++y)
    for (int64_t x = b.min_x; x < b.max_x; ++x) {
      const float want = d.get(x, y);
      if (std::abs(m.cell(x, y) - want) > tol || m.observed(x, y) != d.has(x, y)) {
        if (++bad <= 5)
          ADD_FAILURE() << "cell (" << x << ", " << y << "): map " << m.cell(x, y) << " observed " << m.observed(x, y)
                        << ", dense " << want << " observed " << d.has(x, y);
      }
    }
  EXPECT_EQ(bad, 0);
}

inline double WrapPi(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

// The dense reference, written independently of the library: the model's value at a
// cell centre (nearest beam by wrapped angle, within half the aperture; radial cell
// i = ceil((rho - first)/cell) - 1).
inline float ReferenceValueAt(const PolarModel& model, const Pose2& T_world_sensor, double x, double y) {
  const Eigen::Vector2d p = T_world_sensor.inverse() * Eigen::Vector2d(x, y);
  const double rho = p.norm(), phi = std::atan2(p.y(), p.x());
  const BeamGeometry& g = model.beams();
  int best = -1;
  double best_d = 1e9;
  for (int b = 0; b < g.beam_count; ++b) {
    const double d = std::abs(WrapPi(phi - g.angleOf(b)));
    if (d < best_d) best_d = d, best = b;
  }
  if (best_d > 0.5 * g.beam_aperture_rad) return 0.0f;
  const double t = (rho - model.radial().first_range_m) / model.radial().cell_m;
  if (t <= 0.0) return 0.0f;
  const int i = static_cast<int>(std::ceil(t)) - 1;
  if (i >= model.radial().cell_count) return 0.0f;
  return model.at(best, i);
}

struct ScanSpec {
  BeamGeometry beams;
  RadialGeometry radial;
  bool per_beam_empty = false;  // l_emp varying with the hit cell, as the Dirac model has
};

// A Dirac-shaped model: l_emp before the hit cell, l_occ at it, 0 behind; some beams
// have no return (all 0).
inline PolarModel MakeDiracLike(const ScanSpec& spec, std::mt19937& rng) {
  PolarModel m(spec.beams, spec.radial);
  std::uniform_int_distribution<int> hit(1, spec.radial.cell_count);
  for (int b = 0; b < spec.beams.beam_count; ++b) {
    if (rng() % 9 == 0) continue;  // no return
    const int z = hit(rng);
    const float l_emp = spec.per_beam_empty ? -2.0f - 0.001f * static_cast<float>(z) : -2.2f;
    for (int i = 0; i < z - 1; ++i) m.at(b, i) = l_emp;
    m.at(b, z - 1) = 3.1f;
  }
  return m;
}

inline ScanSpec Laser180() {
  ScanSpec s;
  s.beams = {-M_PI / 2, M_PI / 90, 91, M_PI / 90};
  s.radial = {0.0, 0.1, 40};
  return s;
}

// A map with scattered cells and one saturated block (every node kind).
inline WaveletMap RandomMap(uint32_t seed, int cells = 400) {
  std::mt19937 rng(seed);
  WaveletMap m(WaveletMapOptions{0.05});
  std::uniform_int_distribution<int64_t> pos(-200, 199);
  for (int i = 0; i < cells; ++i)
    EXPECT_TRUE(m.addDelta(pos(rng), pos(rng), std::uniform_real_distribution<float>(-7, 7)(rng)).ok());
  std::vector<float> p(40 * 40, -7.0f);
  EXPECT_TRUE(m.addPatch({-100, 30, -60, 70}, p.data()).ok());
  return m;
}

}  // namespace tessera::testing
