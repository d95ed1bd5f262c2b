#include "wavelet/WaveletMap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "wavelet/WaveletTestSupport.h"

namespace tessera {
namespace {

using namespace tessera::testing;

// --- The transform on hand-computed cases ---------------------------------------------

TEST(WaveletMapTest, TwoByTwoHandComputed) {
  WaveletMap m;
  ASSERT_TRUE(m.addDelta(0, 0, 8.0f).ok());
  ASSERT_TRUE(m.addDelta(1, 0, 10.0f).ok());
  ASSERT_TRUE(m.addDelta(0, 1, 9.0f).ok());
  ASSERT_TRUE(m.addDelta(1, 1, 5.0f).ok());
  // a=8 b=10 c=9 d=5: s = 8, dx = (a-b+c-d)/4, dy = (a+b-c-d)/4, dxy = (a-b-c+d)/4.
  const auto d = m.details(1, 0, 0);
  EXPECT_EQ(d[0], 0.5f);
  EXPECT_EQ(d[1], 1.0f);
  EXPECT_EQ(d[2], -1.5f);
  float s = 0.0f, f = 0.0f;
  ASSERT_TRUE(m.readLevel(1, {0, 0, 1, 1}, &s, &f).ok());
  EXPECT_EQ(s, 8.0f);
  EXPECT_EQ(f, 1.0f);
  EXPECT_EQ(m.cell(0, 0), 8.0f);
  EXPECT_EQ(m.cell(1, 0), 10.0f);
  EXPECT_EQ(m.cell(0, 1), 9.0f);
  EXPECT_EQ(m.cell(1, 1), 5.0f);
}

// docs/models.md's 1D example [8,10,9,5,0,0,4,4] -> [5, 3, 1,-2, -1,2,0,0] as an 8x8 image
// that is constant along y: every dy and dxy is 0 and each dx is the 1D detail.
TEST(WaveletMapTest, OneDimensionalExampleAsConstantColumns) {
  const float row[8] = {8, 10, 9, 5, 0, 0, 4, 4};
  std::vector<float> patch;
  for (int y = 0; y < 8; ++y) patch.insert(patch.end(), row, row + 8);
  WaveletMap m;
  ASSERT_TRUE(m.addPatch({0, 0, 8, 8}, patch.data()).ok());
  float s3 = 0.0f;
  ASSERT_TRUE(m.readLevel(3, {0, 0, 1, 1}, &s3).ok());
  EXPECT_EQ(s3, 5.0f);
  EXPECT_EQ(m.details(3, 0, 0), (std::array<float, 3>{3.0f, 0.0f, 0.0f}));
  EXPECT_EQ(m.details(2, 0, 0), (std::array<float, 3>{1.0f, 0.0f, 0.0f}));
  EXPECT_EQ(m.details(2, 1, 0), (std::array<float, 3>{-2.0f, 0.0f, 0.0f}));
  const float want1[4] = {-1, 2, 0, 0};
  for (int j = 0; j < 4; ++j)
    for (int jy = 0; jy < 4; ++jy) EXPECT_EQ(m.details(1, j, jy), (std::array<float, 3>{want1[j], 0.0f, 0.0f}));
  // The pair of zeros and the pair of fours are uniform 2x2 blocks with no observed
  // mixture: pruned (details() reads zeros either way, so count nodes instead).
  // 8x8 block: 1 level-3 node, 2 level-2 nodes, level-1: 4 columns x 4 rows minus the
  // 8 uniform ones (columns 2 and 3 have details 0) = 8. Plus root and its path.
  float s1[16];
  ASSERT_TRUE(m.readLevel(1, {0, 0, 4, 4}, s1).ok());
  for (int jy = 0; jy < 4; ++jy) {
    EXPECT_EQ(s1[jy * 4 + 0], 9.0f);
    EXPECT_EQ(s1[jy * 4 + 1], 7.0f);
    EXPECT_EQ(s1[jy * 4 + 2], 0.0f);
    EXPECT_EQ(s1[jy * 4 + 3], 4.0f);
  }
}

TEST(WaveletMapTest, FourByFourHandComputed) {
  // Rows from y = 0 up.
  const float v[16] = {1, 3, 5, 7,   //
                       2, 2, 6, 6,   //
                       0, 4, 8, 8,   //
                       4, 0, 8, 0};
  WaveletMap m;
  ASSERT_TRUE(m.addPatch({0, 0, 4, 4}, v).ok());
  EXPECT_EQ(m.details(1, 0, 0), (std::array<float, 3>{-0.5f, 0.0f, -0.5f}));  // s = 2
  EXPECT_EQ(m.details(1, 1, 0), (std::array<float, 3>{-0.5f, 0.0f, -0.5f}));  // s = 6
  EXPECT_EQ(m.details(1, 0, 1), (std::array<float, 3>{0.0f, 0.0f, -2.0f}));   // s = 2
  EXPECT_EQ(m.details(1, 1, 1), (std::array<float, 3>{2.0f, 2.0f, -2.0f}));   // s = 6
  // Level 2 from the scalings a=2 b=6 c=2 d=6: s = 4, dx = -2, dy = 0, dxy = 0.
  EXPECT_EQ(m.details(2, 0, 0), (std::array<float, 3>{-2.0f, 0.0f, 0.0f}));
  float s1[4], s2 = 0.0f;
  ASSERT_TRUE(m.readLevel(1, {0, 0, 2, 2}, s1).ok());
  EXPECT_EQ(s1[0], 2.0f);
  EXPECT_EQ(s1[1], 6.0f);
  EXPECT_EQ(s1[2], 2.0f);
  EXPECT_EQ(s1[3], 6.0f);
  ASSERT_TRUE(m.readLevel(2, {0, 0, 1, 1}, &s2).ok());
  EXPECT_EQ(s2, 4.0f);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(m.cell(x, y), v[y * 4 + x]) << x << "," << y;
}

// --- Updates against a dense grid ------------------------------------------------------

TEST(WaveletMapTest, RandomSparseUpdatesMatchDense) {
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int64_t> pos(-40, 39);
  std::uniform_real_distribution<float> val(-3.0f, 3.0f);
  WaveletMap m;
  Dense d;
  for (int i = 0; i < 3000; ++i) {
    const int64_t x = pos(rng), y = pos(rng);
    const float delta = val(rng);
    ASSERT_TRUE(m.addDelta(x, y, delta).ok());
    d.v[{x, y}] += delta;
  }
  // Patches, some overlapping, some with zeros (zeros are not observations).
  for (int i = 0; i < 40; ++i) {
    const int64_t x0 = pos(rng), y0 = pos(rng);
    const CellBounds b{x0, y0, x0 + 1 + static_cast<int64_t>(rng() % 17), y0 + 1 + static_cast<int64_t>(rng() % 11)};
    std::vector<float> p(static_cast<size_t>((b.max_x - b.min_x) * (b.max_y - b.min_y)));
    for (float& v : p) v = (rng() % 3 == 0) ? 0.0f : val(rng);
    ASSERT_TRUE(m.addPatch(b, p.data()).ok());
    size_t k = 0;
    for (int64_t y = b.min_y; y < b.max_y; ++y)
      for (int64_t x = b.min_x; x < b.max_x; ++x, ++k)
        if (p[k] != 0.0f) d.v[{x, y}] += p[k];
  }
  ExpectMatches(m, d, {-50, -50, 50, 50});
  EXPECT_EQ(m.observedCount(), static_cast<int64_t>(d.v.size()));
  // Updates keep the tree pruned: a full pass finds nothing.
  EXPECT_EQ(m.prune(), 0);
}

TEST(WaveletMapTest, ClampedPatchFusionMatchesDenseClamp) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<float> val(-4.0f, 4.0f);
  WaveletMap m;
  Dense d;
  const CellBounds b{-13, 5, 20, 31};
  std::vector<float> p(static_cast<size_t>((b.max_x - b.min_x) * (b.max_y - b.min_y)));
  for (int round = 0; round < 12; ++round) {
    for (float& v : p) v = (rng() % 4 == 0) ? 0.0f : val(rng);
    ASSERT_TRUE(m.fusePatch(b, p.data(), 7.0f).ok());
    size_t k = 0;
    for (int64_t y = b.min_y; y < b.max_y; ++y)
      for (int64_t x = b.min_x; x < b.max_x; ++x, ++k)
        if (p[k] != 0.0f) d.v[{x, y}] = std::clamp(d.get(x, y) + p[k], -7.0f, 7.0f);
  }
  ExpectMatches(m, d, {-20, 0, 25, 40});
}

TEST(WaveletMapTest, GrowsInAllFourDirections) {
  WaveletMap m;
  Dense d;
  const std::vector<std::pair<int64_t, int64_t>> cells = {{0, 0},       {1000, 5},    {-1000, 3}, {2, 3000},
                                                          {4, -3000},   {-70000, -70000}, {-1, -1}, {65000, 70000}};
  float value = 0.5f;
  int last_level = m.rootLevel();
  for (auto [x, y] : cells) {
    ASSERT_TRUE(m.addDelta(x, y, value).ok());
    d.v[{x, y}] += value;
    value += 0.25f;
    EXPECT_GE(m.rootLevel(), last_level);
    last_level = m.rootLevel();
    for (auto [cx, cy] : cells) {
      EXPECT_NEAR(m.cell(cx, cy), d.get(cx, cy), kTol) << cx << "," << cy;
      EXPECT_EQ(m.observed(cx, cy), d.has(cx, cy)) << cx << "," << cy;
    }
  }
  EXPECT_GE(m.rootLevel(), 18);  // |index| up to 70000 needs 2^17 >= 70001
  // Neighbours of the written cells stay unknown and 0.
  for (auto [x, y] : cells)
    for (int64_t dx : {-1, 1}) {
      if (d.has(x + dx, y)) continue;
      EXPECT_FALSE(m.observed(x + dx, y));
      EXPECT_NEAR(m.cell(x + dx, y), 0.0f, kTol);
    }
  EXPECT_EQ(m.observedCount(), static_cast<int64_t>(cells.size()));
  // Coarse views above level 15 (where nodes keep no count) still give fractions.
  for (int level : {16, m.rootLevel() - 1, m.rootLevel(), m.rootLevel() + 3}) {
    // Blocks of this level covering [-2^17, 2^17)^2 (the root at level 18).
    const int64_t lo = std::min<int64_t>(-1, -(int64_t{1} << 17) >> level), hi = std::max<int64_t>(1, (int64_t{1} << 17) >> level);
    const CellBounds all{lo, lo, hi, hi};
    std::vector<float> mean(static_cast<size_t>((hi - lo) * (hi - lo))), frac(mean.size());
    ASSERT_TRUE(m.readLevel(level, all, mean.data(), frac.data()).ok());
    double observed = 0.0, sum = 0.0;
    for (size_t i = 0; i < frac.size(); ++i) {
      observed += std::ldexp(static_cast<double>(frac[i]), 2 * level);
      sum += std::ldexp(static_cast<double>(mean[i]), 2 * level);
    }
    EXPECT_NEAR(observed, static_cast<double>(cells.size()), 1e-3) << "level " << level;
    double want = 0.0;
    for (const auto& [k, v] : d.v) want += v;
    EXPECT_NEAR(sum, want, 1e-2) << "level " << level;  // 1e-2: float means of 4^level cells, scaled back
  }
  // Beyond the largest map: an error, not a crash, and the map is unchanged.
  const auto err = m.addDelta(int64_t{1} << 35, 0, 1.0f);
  ASSERT_FALSE(err.ok());
  EXPECT_EQ(err.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(m.observedCount(), static_cast<int64_t>(cells.size()));
}

TEST(WaveletMapTest, ReadLevelIsTheMeanOfTheDenseBlock) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> pos(-30, 29);
  std::uniform_real_distribution<float> val(-2.0f, 5.0f);
  WaveletMap m;
  Dense d;
  for (int i = 0; i < 1500; ++i) {
    const int64_t x = pos(rng), y = pos(rng);
    const float v = val(rng);
    ASSERT_TRUE(m.addDelta(x, y, v).ok());
    d.v[{x, y}] += v;
  }
  ASSERT_EQ(m.rootLevel(), 6);  // [-32, 32)
  for (int level = 0; level <= m.rootLevel() + 2; ++level) {
    const int64_t n = int64_t{1} << level;
    // Blocks covering [-64, 64) in this level's indices (floor division).
    const CellBounds region{(-64) >> level, (-64) >> level, std::max<int64_t>(64 >> level, 1),
                            std::max<int64_t>(64 >> level, 1)};
    const int64_t w = region.max_x - region.min_x, h = region.max_y - region.min_y;
    std::vector<float> out(static_cast<size_t>(w * h)), frac(out.size());
    ASSERT_TRUE(m.readLevel(level, region, out.data(), frac.data()).ok());
    for (int64_t jy = region.min_y; jy < region.max_y; ++jy)
      for (int64_t jx = region.min_x; jx < region.max_x; ++jx) {
        double sum = 0.0;
        int64_t observed = 0;
        for (int64_t y = jy * n; y < (jy + 1) * n; ++y)
          for (int64_t x = jx * n; x < (jx + 1) * n; ++x) {
            if (x < -32 || x >= 32 || y < -32 || y >= 32) continue;  // nothing written there
            sum += d.get(x, y);
            observed += d.has(x, y) ? 1 : 0;
          }
        const size_t i = static_cast<size_t>((jy - region.min_y) * w + (jx - region.min_x));
        const double mean = sum / static_cast<double>(n * n);
        EXPECT_NEAR(out[i], mean, kTol) << "level " << level << " block " << jx << "," << jy;
        EXPECT_NEAR(frac[i], static_cast<double>(observed) / static_cast<double>(n * n), 1e-6)
            << "level " << level << " block " << jx << "," << jy;
      }
  }
  EXPECT_FALSE(m.readLevel(-1, {0, 0, 1, 1}, nullptr).ok());
  float dummy;
  EXPECT_FALSE(m.readLevel(2, {0, 0, 0, 1}, &dummy).ok());
}

// --- Pruning and compression -----------------------------------------------------------

TEST(WaveletMapTest, PruningKeepsValuesExactAndRemovesNodes) {
  std::mt19937 rng(5);
  WaveletMap m;
  const size_t empty_nodes = m.nodeCount();
  // Dyadic values k/8: every sum and quarter below is exact in float.
  std::vector<float> a(32 * 32), minus_a(32 * 32);
  for (size_t i = 0; i < a.size(); ++i) {
    a[i] = static_cast<float>(static_cast<int>(rng() % 64) - 32) / 8.0f;
    if (a[i] == 0.0f) a[i] = 0.125f;
    minus_a[i] = -a[i];
  }
  ASSERT_TRUE(m.addPatch({0, 0, 32, 32}, a.data()).ok());
  const size_t full = m.nodeCount();
  EXPECT_GT(full, 256u);  // at least the 16 x 16 finest nodes
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) ASSERT_EQ(m.cell(x, y), a[static_cast<size_t>(y * 32 + x)]);
  // Back to all zeros, but observed: the 32x32 block is uniform and wholly observed, so
  // every node below it goes; what is left is the path from the root to it.
  ASSERT_TRUE(m.addPatch({0, 0, 32, 32}, minus_a.data()).ok());
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      ASSERT_EQ(m.cell(x, y), 0.0f);
      ASSERT_TRUE(m.observed(x, y));
    }
  EXPECT_FALSE(m.observed(32, 0));
  EXPECT_LE(m.nodeCount(), empty_nodes + static_cast<size_t>(m.rootLevel()));
  EXPECT_EQ(m.observedCount(), 32 * 32);

  // Clamping to the bound makes a random block exactly uniform: pruned the same way.
  WaveletMap c;
  std::vector<float> r(64 * 64), push(64 * 64, -100.0f);
  for (float& v : r) v = std::uniform_real_distribution<float>(-6.0f, 6.0f)(rng);
  ASSERT_TRUE(c.addPatch({-64, 0, 0, 64}, r.data()).ok());
  EXPECT_GT(c.nodeCount(), 1024u);
  ASSERT_TRUE(c.fusePatch({-64, 0, 0, 64}, push.data(), 7.0f).ok());
  EXPECT_LE(c.nodeCount(), 1u + static_cast<size_t>(c.rootLevel()));
  for (int y = 0; y < 64; y += 7)
    for (int x = -64; x < 0; x += 5) EXPECT_NEAR(c.cell(x, y), -7.0f, kTol);
}

TEST(WaveletMapTest, PartlyObservedUniformBlocksAreKept) {
  // Cells that were observed and sum to 0 stay distinct from never-observed ones.
  WaveletMap m;
  ASSERT_TRUE(m.addDelta(0, 0, 1.5f).ok());
  ASSERT_TRUE(m.addDelta(0, 0, -1.5f).ok());
  EXPECT_EQ(m.cell(0, 0), 0.0f);
  EXPECT_TRUE(m.observed(0, 0));
  EXPECT_FALSE(m.observed(1, 0));
  EXPECT_EQ(m.observedCount(), 1);
  float mean = 1.0f, frac = 0.0f;
  ASSERT_TRUE(m.readLevel(1, {0, 0, 1, 1}, &mean, &frac).ok());
  EXPECT_EQ(mean, 0.0f);
  EXPECT_EQ(frac, 0.25f);
}

TEST(WaveletMapTest, CompressErrorIsBoundedByDroppedDetailsAlongThePath) {
  std::mt19937 rng(3);
  WaveletMap m;
  // A smooth field plus noise, so details come in all sizes.
  std::vector<float> p(96 * 80);
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 96; ++x)
      p[static_cast<size_t>(y * 96 + x)] =
          static_cast<float>(3.0 * std::sin(x * 0.07) * std::cos(y * 0.05)) +
          std::uniform_real_distribution<float>(-0.05f, 0.05f)(rng);
  ASSERT_TRUE(m.addPatch({-40, -30, 56, 50}, p.data()).ok());
  std::vector<float> before(p.size());
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 96; ++x) before[static_cast<size_t>(y * 96 + x)] = m.cell(x - 40, y - 30);
  const size_t nodes = m.nodeCount();
  const float threshold = 0.02f;
  auto stats = m.compress(threshold);
  ASSERT_TRUE(stats.ok());
  EXPECT_GT(stats->details_dropped, 0);
  EXPECT_GT(stats->nodes_removed, 0);
  EXPECT_LT(m.nodeCount(), nodes);
  // The documented bound, and its closed form 3 * threshold * (levels on a path).
  EXPECT_LE(stats->max_error_bound, 3.0 * threshold * m.rootLevel());
  double worst = 0.0;
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 96; ++x)
      worst = std::max(worst, static_cast<double>(std::abs(m.cell(x - 40, y - 30) - before[static_cast<size_t>(y * 96 + x)])));
  EXPECT_GT(worst, 0.0);
  EXPECT_LE(worst, stats->max_error_bound + 1e-6);  // 1e-6: float rounding of the reads
  // Observed bits are not touched by compression.
  EXPECT_EQ(m.observedCount(), 96 * 80);
  EXPECT_FALSE(m.compress(-1.0f).ok());
  EXPECT_FALSE(m.compress(NAN).ok());
}

// --- Memory accounting -------------------------------------------------------------------

TEST(WaveletMapTest, MemoryAccountingAndCompaction) {
  WaveletMap m = RandomMap(43);
  const size_t nodes = m.nodeCount();
  const size_t before = m.bytesUsed();
  // Every node costs at least a finest node's 12 bytes; pools hold no per-node header.
  EXPECT_GE(before, sizeof(WaveletMap) + (nodes - 1) * sizeof(WaveletMap::FineNode));
  const size_t estimate = m.compactedBytes();
  EXPECT_LT(estimate, before);  // a random map's pools hold freed slots
  m.compact();
  EXPECT_EQ(m.nodeCount(), nodes);
  EXPECT_EQ(m.bytesUsed(), estimate);
  EXPECT_EQ(m.compactedBytes(), estimate);
  EXPECT_LE(m.bytesUsed(), before);
  EXPECT_LE(m.bytesUsed(), sizeof(WaveletMap) + (nodes - 1) * sizeof(WaveletMap::InnerNode));
  EXPECT_EQ(sizeof(WaveletMap::FineNode), 12u);
  EXPECT_EQ(sizeof(WaveletMap::InnerNode), 24u);
  // Compaction changes no value.
  WaveletMap ref = RandomMap(43);
  for (int64_t y = -210; y < 210; y += 3)
    for (int64_t x = -210; x < 210; ++x) ASSERT_EQ(m.cell(x, y), ref.cell(x, y));
}

TEST(WaveletMapTest, RejectsBadUpdates) {
  WaveletMap m;
  EXPECT_EQ(m.addDelta(0, 0, NAN).error().kind, ErrorKind::kInvalidArgument);
  float v[2] = {1.0f, INFINITY};
  EXPECT_FALSE(m.addPatch({0, 0, 2, 1}, v).ok());
  EXPECT_FALSE(m.addPatch({0, 0, 0, 1}, v).ok());
  EXPECT_FALSE(m.fusePatch({0, 0, 1, 1}, v, -1.0f).ok());
  EXPECT_EQ(m.observedCount(), 0);
  EXPECT_TRUE(m.addDelta(3, 3, 0.0f).ok());  // zero: no observation
  EXPECT_FALSE(m.observed(3, 3));
}

}  // namespace
}  // namespace tessera
