#pragma once
// Test helpers shared by the wavelet octree's tests: a dense reference volume written
// independently of the library, its comparison with the tree, and random trees.
// Header-only, no library of its own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "wavelet/WaveletOctree.h"

namespace tessera::testing {

// A dense cube [lo, lo + n)^3 of log-odds in double (the exact values the tree should
// hold) with an observed flag per voxel; voxels outside are unknown.
struct DenseVolume {
  int64_t lo, n;
  std::vector<double> value;
  std::vector<uint8_t> observed;
  double max_abs = 0.0;  // the largest |value| ever held (V_max of the lossless bound)

  DenseVolume(int64_t lo_, int64_t n_)
      : lo(lo_), n(n_), value(static_cast<size_t>(n_ * n_ * n_), 0.0), observed(static_cast<size_t>(n_ * n_ * n_), 0) {}
  bool inside(int64_t x, int64_t y, int64_t z) const {
    return x >= lo && x < lo + n && y >= lo && y < lo + n && z >= lo && z < lo + n;
  }
  size_t index(int64_t x, int64_t y, int64_t z) const { return static_cast<size_t>(((z - lo) * n + (y - lo)) * n + (x - lo)); }
  double get(int64_t x, int64_t y, int64_t z) const { return inside(x, y, z) ? value[index(x, y, z)] : 0.0; }
  bool has(int64_t x, int64_t y, int64_t z) const { return inside(x, y, z) && observed[index(x, y, z)] != 0; }

  // new = old + u (or clamp(old + u)) where u != 0, as WorldGrid::add.
  void add(int64_t x, int64_t y, int64_t z, double u, UpdateRule rule, double clamp) {
    if (u == 0.0) return;
    const size_t i = index(x, y, z);
    value[i] = rule == UpdateRule::kAddClamped ? std::clamp(value[i] + u, -clamp, clamp) : value[i] + u;
    observed[i] = 1;
    max_abs = std::max(max_abs, std::abs(value[i]));
  }
  void addBox(const VoxelBox& b, double u, UpdateRule rule, double clamp) {
    for (int64_t z = b.min_z; z < b.max_z; ++z)
      for (int64_t y = b.min_y; y < b.max_y; ++y)
        for (int64_t x = b.min_x; x < b.max_x; ++x) add(x, y, z, u, rule, clamp);
  }
  void addPatch(const VoxelBox& b, const std::vector<float>& d, UpdateRule rule, double clamp) {
    const int64_t w = b.max_x - b.min_x, h = b.max_y - b.min_y;
    for (int64_t z = b.min_z; z < b.max_z; ++z)
      for (int64_t y = b.min_y; y < b.max_y; ++y)
        for (int64_t x = b.min_x; x < b.max_x; ++x)
          add(x, y, z, d[static_cast<size_t>(((z - b.min_z) * h + (y - b.min_y)) * w + (x - b.min_x))], rule, clamp);
  }
  // Sum and observed count over a block (its voxels outside the cube are unknown, 0).
  void blockStats(const BlockKey& k, double& sum, uint64_t& count) const {
    const VoxelBox b = k.box();
    sum = 0.0;
    count = 0;
    for (int64_t z = std::max(b.min_z, lo); z < std::min(b.max_z, lo + n); ++z)
      for (int64_t y = std::max(b.min_y, lo); y < std::min(b.max_y, lo + n); ++y)
        for (int64_t x = std::max(b.min_x, lo); x < std::min(b.max_x, lo + n); ++x) {
          sum += value[index(x, y, z)];
          count += observed[index(x, y, z)];
        }
  }
};

// The bound stated in wavelet/WaveletOctree.h: after `updates` updates (growth steps
// included) of a tree of root level L, |voxel - exact| <= (U (1 + 7 L) + 1) 2^-24 V_max.
inline double LosslessBound(int64_t updates, int root_level, double max_abs) {
  return (static_cast<double>(updates) * (1.0 + 7.0 * root_level) + 1.0) * std::ldexp(max_abs, -24);
}

// Every voxel of the cube (and a one-voxel shell around it): value within tol, state
// exactly. Returns the largest error seen.
inline double ExpectVoxelsMatch(const WaveletOctree& t, const DenseVolume& d, double tol) {
  int bad = 0;
  double worst = 0.0;
  for (int64_t z = d.lo - 1; z < d.lo + d.n + 1; ++z)
    for (int64_t y = d.lo - 1; y < d.lo + d.n + 1; ++y)
      for (int64_t x = d.lo - 1; x < d.lo + d.n + 1; ++x) {
        const VoxelRead r = t.voxel({x, y, z});
        const double err = std::abs(r.log_odds - d.get(x, y, z));
        worst = std::max(worst, err);
        const bool state_ok = (r.state == VoxelState::kObserved) == d.has(x, y, z);
        if ((err > tol || !state_ok) && ++bad <= 5)
          ADD_FAILURE() << "voxel (" << x << ", " << y << ", " << z << "): tree " << r.log_odds << " observed "
                        << (r.state == VoxelState::kObserved) << ", dense " << d.get(x, y, z) << " observed "
                        << d.has(x, y, z) << " (tolerance " << tol << ")";
      }
  EXPECT_EQ(bad, 0);
  return worst;
}

// Every block of every level 1..max_level that meets the cube: mean within tol, observed
// count exactly, observed mean within tol * voxels / observed (the division amplifies
// the mean's error; wavelet/WaveletOctree.h).
inline void ExpectBlocksMatch(const WaveletOctree& t, const DenseVolume& d, int max_level, double tol) {
  int bad = 0;
  for (int level = 1; level <= max_level; ++level) {
    const int64_t j0 = d.lo >> level, j1 = (d.lo + d.n - 1) >> level;
    for (int64_t jz = j0; jz <= j1; ++jz)
      for (int64_t jy = j0; jy <= j1; ++jy)
        for (int64_t jx = j0; jx <= j1; ++jx) {
          const BlockKey k{level, jx, jy, jz};
          auto r = t.block(k);
          ASSERT_TRUE(r.ok()) << r.error().ToString();
          double sum;
          uint64_t count;
          d.blockStats(k, sum, count);
          const double voxels = std::ldexp(1.0, 3 * level);
          const double mean = sum / voxels, observed_mean = count ? sum / static_cast<double>(count) : 0.0;
          const double otol = count ? tol * voxels / static_cast<double>(count) : 0.0;
          const bool ok = std::abs(r->mean_log_odds - mean) <= tol && r->observed_voxels == count &&
                          r->voxels == static_cast<uint64_t>(voxels) &&
                          std::abs(r->observed_mean_log_odds - observed_mean) <= otol;
          if (!ok && ++bad <= 5)
            ADD_FAILURE() << "block level " << level << " (" << jx << ", " << jy << ", " << jz << "): tree mean "
                          << r->mean_log_odds << " observed " << r->observed_voxels << " observed mean "
                          << r->observed_mean_log_odds << "; dense " << mean << ", " << count << ", " << observed_mean;
        }
  }
  EXPECT_EQ(bad, 0);
}

// A tree with every kind of node: scattered voxels, a uniform observed block, a
// non-uniform patch, an observed zero, growth in several directions.
inline WaveletOctree RandomOctree(uint32_t seed, int voxels = 200) {
  std::mt19937 rng(seed);
  WaveletOctree t(WaveletOctreeOptions{0.05, 21, 7.0f});
  std::uniform_int_distribution<int64_t> pos(-40, 39);
  std::uniform_real_distribution<float> val(-7.0f, 7.0f);
  for (int i = 0; i < voxels; ++i) EXPECT_TRUE(t.addDelta({pos(rng), pos(rng), pos(rng)}, val(rng)).ok());
  EXPECT_TRUE(t.addBlock({3, -2, 1, 0}, -5.0f).ok());
  std::vector<float> p(5 * 6 * 7);
  for (float& v : p) v = rng() % 3 == 0 ? 0.0f : val(rng);
  EXPECT_TRUE(t.addPatch({3, 4, 5, 8, 10, 12}, p).ok());
  EXPECT_TRUE(t.addDelta({-1, -1, -1}, 2.0f).ok());
  EXPECT_TRUE(t.addDelta({-1, -1, -1}, -2.0f).ok());
  return t;
}

}  // namespace tessera::testing
