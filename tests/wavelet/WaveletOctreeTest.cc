#include "wavelet/WaveletOctree.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "wavelet/WaveletOctreeTestSupport.h"

namespace tessera {
namespace {

using namespace tessera::testing;
using Details = std::array<float, 7>;

// --- The transform on hand-computed cases ---------------------------------------------

TEST(WaveletOctreeTest, TwoByTwoByTwoHandComputed) {
  // Voxel q = x + 2y + 4z of [0, 2)^3 (patch order: x fastest, then y, then z).
  const std::vector<float> c = {8, 10, 9, 5, 0, 0, 4, 4};
  WaveletOctree t;
  ASSERT_TRUE(t.addPatch({0, 0, 0, 2, 2, 2}, c).ok());
  // s = (8+10+9+5+0+0+4+4)/8 = 40/8 = 5; d_m = (1/8) sum (-1)^popcount(m&q) c_q:
  //   x   (+ - + - + - + -): 8-10+9-5+0-0+4-4 =  2 -> 0.25
  //   y   (+ + - - + + - -): 8+10-9-5+0+0-4-4 = -4 -> -0.5
  //   xy  (+ - - + + - - +): 8-10-9+5+0-0-4+4 = -6 -> -0.75
  //   z   (+ + + + - - - -): 8+10+9+5-0-0-4-4 = 24 -> 3
  //   xz  (+ - + - - + - +): 8-10+9-5-0+0-4+4 =  2 -> 0.25
  //   yz  (+ + - - - - + +): 8+10-9-5-0-0+4+4 = 12 -> 1.5
  //   xyz (+ - - + - + + -): 8-10-9+5-0+0+4-4 = -6 -> -0.75
  EXPECT_EQ(t.details({1, 0, 0, 0}), (Details{0.25f, -0.5f, -0.75f, 3.0f, 0.25f, 1.5f, -0.75f}));
  // The root (level 2, [-2, 2)^3) holds this block as child 7, the other seven are 0:
  // its scaling is 5/8 and every detail is +-5/8 with the sign of child 7.
  EXPECT_EQ(t.rootLevel(), 2);
  EXPECT_EQ(t.rootScaling(), 0.625f);
  auto b = t.block({1, 0, 0, 0});
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->mean_log_odds, 5.0f);
  // The two zero deltas observe nothing: 6 observed voxels, their mean 40/6.
  EXPECT_EQ(b->observed_voxels, 6u);
  EXPECT_EQ(b->voxels, 8u);
  EXPECT_FLOAT_EQ(b->observed_mean_log_odds, 40.0f / 6.0f);
  for (int q = 0; q < 8; ++q) {
    const VoxelRead r = t.voxel({q & 1, (q >> 1) & 1, q >> 2});
    EXPECT_EQ(r.log_odds, c[static_cast<size_t>(q)]) << "voxel " << q;
    EXPECT_EQ(r.state, c[static_cast<size_t>(q)] != 0.0f ? VoxelState::kObserved : VoxelState::kUnknown) << "voxel " << q;
  }
  EXPECT_EQ(t.nodeCount(), 2u);
}

TEST(WaveletOctreeTest, FourByFourByFourHandComputed) {
  // [0, 4)^3 as eight 2x2x2 blocks Q = bx + 2 by + 4 bz with means
  //   M = {4, 2, 6, 0, 0, 0, 2, 2};
  // block 0 holds the voxels {1, 3, 5, 7, 2, 2, 6, 6} (local q = x + 2y + 4z, mean 32/8 = 4),
  // the others are uniform; blocks 3, 4, 5 are observed zeros (+1 then -1).
  const float M[8] = {4, 2, 6, 0, 0, 0, 2, 2};
  const float C0[8] = {1, 3, 5, 7, 2, 2, 6, 6};
  std::vector<float> patch(64);
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) {
        const int Q = (x >> 1) + 2 * (y >> 1) + 4 * (z >> 1), q = (x & 1) + 2 * (y & 1) + 4 * (z & 1);
        patch[static_cast<size_t>((z * 4 + y) * 4 + x)] = Q == 0 ? C0[q] : M[Q];
      }
  WaveletOctree t;
  ASSERT_TRUE(t.addPatch({0, 0, 0, 4, 4, 4}, patch).ok());
  for (const BlockKey k : {BlockKey{1, 1, 1, 0}, BlockKey{1, 0, 0, 1}, BlockKey{1, 1, 0, 1}}) {
    ASSERT_TRUE(t.addBlock(k, 1.0f).ok());
    ASSERT_TRUE(t.addBlock(k, -1.0f).ok());
  }
  EXPECT_EQ(t.rootLevel(), 3);
  // Level 2 (the node of block (0,0,0), from M): s = 16/8 = 2;
  //   x   4-2+6-0+0-0+2-2 =  8 -> 1        y   4+2-6-0+0+0-2-2 = -4 -> -0.5
  //   xy  4-2-6+0+0-0-2+2 = -4 -> -0.5     z   4+2+6+0-0-0-2-2 =  8 -> 1
  //   xz  4-2+6-0-0+0-2+2 =  8 -> 1        yz  4+2-6-0-0-0+2+2 =  4 -> 0.5
  //   xyz 4-2-6+0-0+0+2-2 = -4 -> -0.5
  EXPECT_EQ(t.details({2, 0, 0, 0}), (Details{1.0f, -0.5f, -0.5f, 1.0f, 1.0f, 0.5f, -0.5f}));
  // Level 1, block 0 (from C0, s = 4):
  //   x   1-3+5-7+2-2+6-6 = -4 -> -0.5     y   1+3-5-7+2+2-6-6 = -16 -> -2
  //   xy  1-3-5+7+2-2-6+6 =  0             z   1+3+5+7-2-2-6-6 =   0
  //   xz  1-3+5-7-2+2-6+6 = -4 -> -0.5     yz  1+3-5-7-2-2+6+6 =   0
  //   xyz 1-3-5+7-2+2+6-6 =  0
  EXPECT_EQ(t.details({1, 0, 0, 0}), (Details{-0.5f, -2.0f, 0.0f, 0.0f, -0.5f, 0.0f, 0.0f}));
  // The uniform blocks are pruned (zeros whether pruned or not, so count nodes): the
  // root, the level-2 node, one level-1 node.
  EXPECT_EQ(t.details({1, 1, 0, 0}), Details{});
  EXPECT_EQ(t.nodeCount(), 3u);
  EXPECT_EQ(t.nodeCountsByLevel(), (std::vector<size_t>{0, 1, 1, 1}));
  // Means and observed counts per level: everything observed (the zeros included).
  EXPECT_EQ(t.observedCount(), 64);
  auto b2 = t.block({2, 0, 0, 0});
  ASSERT_TRUE(b2.ok());
  EXPECT_EQ(b2->mean_log_odds, 2.0f);
  EXPECT_EQ(b2->observed_mean_log_odds, 2.0f);
  EXPECT_EQ(b2->observed_voxels, 64u);
  for (int Q = 0; Q < 8; ++Q) {
    auto b1 = t.block({1, Q & 1, (Q >> 1) & 1, Q >> 2});
    ASSERT_TRUE(b1.ok());
    EXPECT_EQ(b1->mean_log_odds, M[Q]) << "block " << Q;
    EXPECT_EQ(b1->observed_voxels, 8u) << "block " << Q;
  }
  // The level-3 block (0,0,0) is [0, 8)^3, of which only [0, 4)^3 is observed: the
  // mean over all 512 voxels is 2 * 64 / 512 = 0.25, over the observed ones 2.
  auto b3 = t.block({3, 0, 0, 0});
  ASSERT_TRUE(b3.ok());
  EXPECT_EQ(b3->mean_log_odds, 0.25f);
  EXPECT_EQ(b3->observed_mean_log_odds, 2.0f);
  EXPECT_EQ(b3->observed_voxels, 64u);
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) {
        const VoxelRead r = t.voxel({x, y, z});
        EXPECT_EQ(r.log_odds, patch[static_cast<size_t>((z * 4 + y) * 4 + x)]);
        EXPECT_EQ(r.state, VoxelState::kObserved);
      }
}

// --- Random volumes against the dense reference ---------------------------------------

struct RandomRun {
  int64_t updates = 0;  // growth steps included (each rewrites the root)
};

// Random points, node-aligned blocks, boxes and sparse patches inside [-16, 16)^3.
void RandomUpdates(WaveletOctree& t, DenseVolume& d, std::mt19937& rng, int count, UpdateRule rule, RandomRun& run) {
  const double clamp = t.options().clamp_log_odds;
  std::uniform_real_distribution<float> val(-3.0f, 3.0f);
  std::uniform_int_distribution<int64_t> pos(d.lo, d.lo + d.n - 1);
  for (int i = 0; i < count; ++i) {
    const int kind = static_cast<int>(rng() % 4);
    const float u = val(rng);
    const int before = t.rootLevel();
    if (kind == 0) {
      const VoxelKey v{pos(rng), pos(rng), pos(rng)};
      ASSERT_TRUE(t.addDelta(v, u, rule).ok());
      d.add(v.x, v.y, v.z, u, rule, clamp);
    } else if (kind == 1) {
      const int level = static_cast<int>(rng() % 4);
      const BlockKey k = BlockKey::Containing({pos(rng), pos(rng), pos(rng)}, level);
      ASSERT_TRUE(t.addBlock(k, u, rule).ok());
      d.addBox(k.box(), u, rule, clamp);
    } else if (kind == 2) {
      VoxelBox b;
      std::tie(b.min_x, b.max_x) = std::minmax(pos(rng), pos(rng));
      std::tie(b.min_y, b.max_y) = std::minmax(pos(rng), pos(rng));
      std::tie(b.min_z, b.max_z) = std::minmax(pos(rng), pos(rng));
      ++b.max_x, ++b.max_y, ++b.max_z;
      ASSERT_TRUE(t.addBox(b, u, rule).ok());
      d.addBox(b, u, rule, clamp);
    } else {
      const int64_t x = pos(rng), y = pos(rng), z = pos(rng);
      const VoxelBox b{x, y, z, std::min(x + 1 + static_cast<int64_t>(rng() % 7), d.lo + d.n),
                       std::min(y + 1 + static_cast<int64_t>(rng() % 7), d.lo + d.n),
                       std::min(z + 1 + static_cast<int64_t>(rng() % 7), d.lo + d.n)};
      std::vector<float> p(static_cast<size_t>((b.max_x - b.min_x) * (b.max_y - b.min_y) * (b.max_z - b.min_z)));
      for (float& v : p) v = rng() % 3 == 0 ? val(rng) : 0.0f;
      ASSERT_TRUE(t.addPatch(b, p, rule).ok());
      d.addPatch(b, p, rule, clamp);
    }
    run.updates += 1 + (t.rootLevel() - before);
  }
}

TEST(WaveletOctreeTest, RandomSparseUpdatesMatchDenseEveryVoxelAndLevel) {
  const uint32_t seed = 20261224;
  std::printf("[ seed ] %u\n", seed);
  std::mt19937 rng(seed);
  WaveletOctree t;
  DenseVolume d(-16, 32);
  RandomRun run;
  RandomUpdates(t, d, rng, 400, UpdateRule::kAdd, run);
  ASSERT_EQ(t.rootLevel(), 5);  // [-16, 16)^3 exactly
  const double bound = LosslessBound(run.updates, t.rootLevel(), d.max_abs);
  ASSERT_LT(bound, 0.05);  // tight enough to catch a real error (the smallest update here is ~1e-3)
  const double worst = ExpectVoxelsMatch(t, d, bound);
  ExpectBlocksMatch(t, d, t.rootLevel() + 1, bound);
  std::printf("[ error ] %d updates, V_max %.3f: largest voxel error %.3g, bound %.3g\n", static_cast<int>(run.updates),
              d.max_abs, worst, bound);
  // The worst case is far from what happens: a few ulps (the quadtree's tolerance).
  EXPECT_LE(worst, 1e-5);
  // The tree is pruned as it goes: a full pass finds nothing to remove.
  EXPECT_EQ(t.prune(), 0);
}

TEST(WaveletOctreeTest, ClampedUpdatesMatchDenseClamp) {
  const uint32_t seed = 7001;
  std::printf("[ seed ] %u\n", seed);
  std::mt19937 rng(seed);
  WaveletOctree t(WaveletOctreeOptions{0.05, 21, 2.5f});
  DenseVolume d(-16, 32);
  RandomRun run;
  RandomUpdates(t, d, rng, 400, UpdateRule::kAddClamped, run);
  // The clamp's snap (2e-6 * clamp) on top of the lossless bound.
  const double tol = LosslessBound(run.updates, t.rootLevel(), d.max_abs) + 2e-6 * 2.5;
  ExpectVoxelsMatch(t, d, tol);
  ExpectBlocksMatch(t, d, t.rootLevel(), tol);
  // Nothing beyond the clamp.
  t.forEachObserved([&](const ObservedBlock& b) { ASSERT_LE(std::abs(b.log_odds), 2.5 + tol); });
}

TEST(WaveletOctreeTest, ClampedBlockUpdateSaturatesAndPrunes) {
  WaveletOctree t(WaveletOctreeOptions{0.05, 21, 7.0f});
  // A non-uniform 8^3 block pushed far below the clamp becomes uniform -7: pruned.
  std::mt19937 rng(5);
  std::vector<float> p(512);
  for (float& v : p) v = std::uniform_real_distribution<float>(-3, 3)(rng);
  ASSERT_TRUE(t.addPatch({0, 0, 0, 8, 8, 8}, p, UpdateRule::kAddClamped).ok());
  EXPECT_GT(t.nodeCount(), 60u);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(t.addBlock({3, 0, 0, 0}, -4.0f, UpdateRule::kAddClamped).ok());
  EXPECT_EQ(t.voxel({3, 5, 7}).log_odds, -7.0f);
  auto b = t.block({3, 0, 0, 0});
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->mean_log_odds, -7.0f);
  EXPECT_EQ(b->observed_voxels, 512u);
  EXPECT_EQ(t.nodeCount(), 1u);
}

TEST(WaveletOctreeTest, BatchedDeltasMatchDenseInTheirGivenOrder) {
  const uint32_t seed = 4242;
  std::printf("[ seed ] %u\n", seed);
  std::mt19937 rng(seed);
  for (const UpdateRule rule : {UpdateRule::kAdd, UpdateRule::kAddClamped}) {
    WaveletOctree t(WaveletOctreeOptions{0.05, 21, 2.0f});
    DenseVolume d(-16, 32);
    std::uniform_int_distribution<int64_t> pos(-16, 15), hot(-2, 1);
    for (int round = 0; round < 5; ++round) {
      std::vector<VoxelDelta> batch;
      for (int i = 0; i < 3000; ++i) {
        // A hot corner gets many deltas per voxel: their order matters when clamped.
        const bool h = i % 3 == 0;
        const VoxelKey v = h ? VoxelKey{hot(rng), hot(rng), hot(rng)} : VoxelKey{pos(rng), pos(rng), pos(rng)};
        const float u = i % 11 == 0 ? 0.0f : std::uniform_real_distribution<float>(-1.5f, 1.5f)(rng);
        batch.push_back({v, u});
        d.add(v.x, v.y, v.z, u, rule, 2.0);
      }
      ASSERT_TRUE(t.addDeltas(batch, rule).ok());
    }
    ExpectVoxelsMatch(t, d, 1e-5);
    ExpectBlocksMatch(t, d, t.rootLevel(), 1e-5);
  }
  // A batch grows the tree to cover every delta; a refused one changes nothing.
  WaveletOctree t;
  ASSERT_TRUE(t.addDeltas(std::vector<VoxelDelta>{{{-500, 3, 9}, 1.0f}, {{700, -2, 0}, -1.0f}}).ok());
  EXPECT_EQ(t.voxel({-500, 3, 9}).log_odds, 1.0f);
  EXPECT_EQ(t.voxel({700, -2, 0}).log_odds, -1.0f);
  EXPECT_EQ(t.rootLevel(), 11);
  const auto bad = t.addDeltas(std::vector<VoxelDelta>{{{0, 0, 0}, 1.0f}, {{0, 0, int64_t{1} << 40}, 1.0f}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(t.addDeltas(std::vector<VoxelDelta>{{{0, 0, 0}, NAN}}).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.voxel({0, 0, 0}).state, VoxelState::kUnknown);
  EXPECT_EQ(t.observedCount(), 2);
}

// --- Block updates cost their path -----------------------------------------------------

TEST(WaveletOctreeTest, NodeAlignedBlockUpdateTouchesOnlyItsPath) {
  WaveletOctree t;
  // 2^5 voxels a side (32768 voxels) wholly free in one step: no node below the block.
  ASSERT_TRUE(t.addBlock({5, 0, 0, 0}, -2.0f).ok());
  EXPECT_EQ(t.rootLevel(), 6);
  EXPECT_EQ(t.nodeCount(), 1u);  // the block is the root's child 7, pruned and observed
  EXPECT_EQ(t.observedCount(), 32768);
  EXPECT_EQ(t.voxel({0, 0, 0}).log_odds, -2.0f);
  EXPECT_EQ(t.voxel({31, 31, 31}).log_odds, -2.0f);
  EXPECT_EQ(t.voxel({32, 31, 31}).state, VoxelState::kUnknown);
  // Onto a stored subtree the shift changes the block's scaling alone: the voxel detail
  // below it is kept and every voxel of the block moves by the delta.
  ASSERT_TRUE(t.addDelta({3, 3, 3}, 1.0f).ok());
  const size_t nodes = t.nodeCount();
  const Details fine = t.details({1, 1, 1, 1});
  ASSERT_TRUE(t.addBlock({5, 0, 0, 0}, 0.5f).ok());
  EXPECT_EQ(t.nodeCount(), nodes);
  EXPECT_EQ(t.details({1, 1, 1, 1}), fine);
  EXPECT_EQ(t.voxel({3, 3, 3}).log_odds, -0.5f);
  EXPECT_EQ(t.voxel({2, 3, 3}).log_odds, -1.5f);
  // Cancelling the point leaves a uniform block again: pruned back to the root.
  ASSERT_TRUE(t.addDelta({3, 3, 3}, -1.0f).ok());
  EXPECT_EQ(t.nodeCount(), 1u);
}

TEST(WaveletOctreeTest, BoxUpdateStoresOnlyItsFaces) {
  WaveletOctree t;
  // [1, 31)^3: the aligned interior takes the delta whole; nodes only where the box's
  // faces cut blocks. A dense fill would need every level-1 node of the block.
  ASSERT_TRUE(t.addBox({1, 1, 1, 31, 31, 31}, -1.0f).ok());
  const std::vector<size_t> levels = t.nodeCountsByLevel();
  EXPECT_LT(levels[1], 4096u / 2);
  DenseVolume d(0, 32);
  d.addBox({1, 1, 1, 31, 31, 31}, -1.0, UpdateRule::kAdd, 7.0);
  ExpectVoxelsMatch(t, d, 1e-6);
}

// --- Growth, pruning, memory, unknown --------------------------------------------------

TEST(WaveletOctreeTest, GrowsInEveryDirectionAndRefusesBeyondItsExtent) {
  WaveletOctree t;
  std::map<std::tuple<int64_t, int64_t, int64_t>, float> want;
  const float values[8] = {1.5f, -2.0f, 3.25f, -0.5f, 6.0f, -6.5f, 0.75f, -1.25f};
  for (int q = 0; q < 8; ++q) {
    const int64_t x = (q & 1) ? 300 : -301, y = (q & 2) ? 77 : -1000, z = (q & 4) ? 5 : -6;
    ASSERT_TRUE(t.addDelta({x, y, z}, values[q]).ok());
    want[{x, y, z}] = values[q];
  }
  EXPECT_EQ(t.rootLevel(), 11);  // [-1024, 1024)^3 holds y = -1000
  for (const auto& [k, v] : want) {
    const VoxelRead r = t.voxel({std::get<0>(k), std::get<1>(k), std::get<2>(k)});
    EXPECT_NEAR(r.log_odds, v, 1e-5);
    EXPECT_EQ(r.state, VoxelState::kObserved);
  }
  EXPECT_EQ(t.observedCount(), 8);
  EXPECT_EQ(t.voxel({0, 0, 0}).state, VoxelState::kUnknown);

  // Growth with data in the tree: a non-uniform block and a uniform observed one, then
  // writes ever further out in every octant, each of which re-roots the tree.
  WaveletOctree g;
  DenseVolume d(-8, 16);
  std::vector<float> p(4 * 4 * 4);
  for (size_t i = 0; i < p.size(); ++i) p[i] = static_cast<float>(i % 5) - 2.0f;
  ASSERT_TRUE(g.addPatch({-2, -2, -2, 2, 2, 2}, p).ok());
  d.addPatch({-2, -2, -2, 2, 2, 2}, p, UpdateRule::kAdd, 7.0);
  ASSERT_TRUE(g.addBlock({2, -1, 0, -1}, 1.25f).ok());
  d.addBox(BlockKey{2, -1, 0, -1}.box(), 1.25, UpdateRule::kAdd, 7.0);
  for (int i = 0; i < 8; ++i) {
    const int64_t r = int64_t{10} << (2 * i);
    const VoxelKey far{(i & 1) ? r : -r, (i & 2) ? r : -r, (i & 4) ? r : -r};
    const int before = g.rootLevel();
    ASSERT_TRUE(g.addDelta(far, 0.5f).ok());
    EXPECT_GT(g.rootLevel(), before);
    EXPECT_NEAR(g.voxel(far).log_odds, 0.5f, 1e-5);
    ExpectVoxelsMatch(g, d, 1e-5);
    int64_t near = 0;
    for (uint8_t o : d.observed) near += o;
    EXPECT_EQ(g.observedCount(), near + i + 1) << "after growing to level " << g.rootLevel();
  }

  WaveletOctree small(WaveletOctreeOptions{0.1, 6, 7.0f});  // at most [-32, 32)^3
  ASSERT_TRUE(small.addDelta({-32, 31, 0}, 1.0f).ok());
  const auto refused = small.addDelta({32, 0, 0}, 1.0f);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().kind, ErrorKind::kOutOfRange);
  EXPECT_NE(refused.error().message.find("beyond the largest octree"), std::string::npos) << refused.error().message;
  EXPECT_FALSE(small.addBox({0, 0, 0, 40, 1, 1}, 1.0f).ok());
  EXPECT_FALSE(small.addBlock({5, 1, 0, 0}, 1.0f).ok());
  EXPECT_EQ(small.rootLevel(), 6);
  EXPECT_EQ(small.observedCount(), 1);
}

TEST(WaveletOctreeTest, PruningReturnsMemory) {
  WaveletOctree t;
  const size_t empty_bytes = t.bytesUsed();
  // Dyadic values (k/8): every sum and mean is exact in float, so adding the negation
  // gives exactly 0 and the nodes go.
  std::mt19937 rng(11);
  std::vector<float> p(16 * 16 * 16), minus(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    p[i] = static_cast<float>(static_cast<int>(rng() % 65) - 32) / 8.0f;
    if (p[i] == 0.0f) p[i] = 0.125f;
    minus[i] = -p[i];
  }
  ASSERT_TRUE(t.addPatch({0, 0, 0, 16, 16, 16}, p).ok());
  const size_t full_nodes = t.nodeCount();
  EXPECT_GT(full_nodes, 500u);  // 512 level-1 nodes of random voxels
  EXPECT_GT(t.bytesUsed(), empty_bytes + 500 * sizeof(WaveletOctree::FineNode));
  ASSERT_TRUE(t.addPatch({0, 0, 0, 16, 16, 16}, minus).ok());
  // [0, 16)^3 is the root's child 7, now uniform (observed 0): only the root is left.
  EXPECT_EQ(t.nodeCount(), 1u);
  EXPECT_EQ(t.observedCount(), 4096);
  EXPECT_EQ(t.voxel({9, 9, 9}).state, VoxelState::kObserved);
  EXPECT_EQ(t.voxel({9, 9, 9}).log_odds, 0.0f);
  // The pools keep their slots for reuse until compacted.
  EXPECT_GT(t.bytesUsed(), t.compactedBytes());
  t.compact();
  EXPECT_EQ(t.bytesUsed(), t.compactedBytes());
  EXPECT_EQ(t.bytesUsed(), empty_bytes);
}

TEST(WaveletOctreeTest, UnknownIsNotObservedZero) {
  WaveletOctree t;
  ASSERT_TRUE(t.addDelta({4, 5, 6}, 1.5f).ok());
  ASSERT_TRUE(t.addDelta({4, 5, 6}, -1.5f).ok());
  ASSERT_TRUE(t.addDelta({4, 5, 7}, 0.0f).ok());  // a zero delta observes nothing
  EXPECT_EQ(t.voxel({4, 5, 6}).state, VoxelState::kObserved);
  EXPECT_EQ(t.voxel({4, 5, 6}).log_odds, 0.0f);
  EXPECT_EQ(t.voxel({4, 5, 7}).state, VoxelState::kUnknown);
  EXPECT_EQ(t.voxel({5, 5, 6}).state, VoxelState::kUnknown);
  EXPECT_EQ(t.voxel({1 << 20, 0, 0}).state, VoxelState::kUnknown);  // outside the root
  EXPECT_EQ(t.observedCount(), 1);
  // The observed zero keeps a node (its block is uniform in value, not in state).
  EXPECT_GT(t.nodeCount(), 1u);
  auto b = t.block({1, 2, 2, 3});
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->observed_voxels, 1u);
  EXPECT_EQ(b->observed_mean_log_odds, 0.0f);
  int visits = 0;
  t.forEachObserved([&](const ObservedBlock& o) {
    ++visits;
    EXPECT_EQ(o.key.level, 0);
    EXPECT_EQ(o.key.x, 4);
    EXPECT_EQ(o.key.z, 6);
  });
  EXPECT_EQ(visits, 1);
  // A block read wholly outside the root: unknown.
  auto far = t.block({2, 1000, 0, 0});
  ASSERT_TRUE(far.ok());
  EXPECT_EQ(far->observed_voxels, 0u);
  EXPECT_EQ(far->mean_log_odds, 0.0f);
}

TEST(WaveletOctreeTest, ForEachObservedCoversEveryObservedVoxelOnce) {
  const uint32_t seed = 99;
  std::mt19937 rng(seed);
  WaveletOctree t;
  DenseVolume d(-16, 32);
  RandomRun run;
  RandomUpdates(t, d, rng, 150, UpdateRule::kAdd, run);
  const VoxelBox region{-5, -16, 0, 9, 16, 3};
  std::vector<int> seen(d.value.size(), 0);
  int blocks = 0;
  t.forEachObserved(region, [&](const ObservedBlock& o) {
    ++blocks;
    const VoxelBox b = o.key.box();
    for (int64_t z = b.min_z; z < b.max_z; ++z)
      for (int64_t y = b.min_y; y < b.max_y; ++y)
        for (int64_t x = b.min_x; x < b.max_x; ++x) {
          ASSERT_TRUE(d.inside(x, y, z));
          if (!region.contains({x, y, z})) continue;
          ++seen[d.index(x, y, z)];
          EXPECT_NEAR(o.log_odds, d.get(x, y, z), 1e-4);
        }
  });
  int missing = 0;
  for (int64_t z = d.lo; z < d.lo + d.n; ++z)
    for (int64_t y = d.lo; y < d.lo + d.n; ++y)
      for (int64_t x = d.lo; x < d.lo + d.n; ++x) {
        const int want = region.contains({x, y, z}) && d.has(x, y, z) ? 1 : 0;
        missing += seen[d.index(x, y, z)] != want;
      }
  EXPECT_EQ(missing, 0);
  // Uniform blocks come whole: fewer visits than observed voxels in the region.
  int observed_in_region = 0;
  for (int64_t z = region.min_z; z < region.max_z; ++z)
    for (int64_t y = region.min_y; y < region.max_y; ++y)
      for (int64_t x = region.min_x; x < region.max_x; ++x) observed_in_region += d.has(x, y, z);
  EXPECT_LT(blocks, observed_in_region);
}

TEST(WaveletOctreeTest, MemoryAccountingCountsPoolsAndNodes) {
  EXPECT_EQ(sizeof(WaveletOctree::FineNode), 32u);
  EXPECT_EQ(sizeof(WaveletOctree::InnerNode), 40u);
  WaveletOctree t = RandomOctree(3);
  const std::vector<size_t> levels = t.nodeCountsByLevel();
  size_t sum = 0;
  for (size_t n : levels) sum += n;
  EXPECT_EQ(sum, t.nodeCount());
  const size_t inner = t.nodeCount() - 1 - levels[1];
  EXPECT_EQ(t.compactedBytes(), sizeof(WaveletOctree) + inner * 40 + levels[1] * 32);
  EXPECT_GE(t.bytesUsed(), t.compactedBytes());
  t.compact();
  EXPECT_EQ(t.bytesUsed(), t.compactedBytes());
}

TEST(WaveletOctreeTest, RejectsBadUpdatesAndOptions) {
  WaveletOctree t;
  EXPECT_EQ(t.addDelta({0, 0, 0}, NAN).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addBox({0, 0, 0, 0, 1, 1}, 1.0f).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addBox({0, 0, 0, 1, 1, 1}, INFINITY).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addBlock({-1, 0, 0, 0}, 1.0f).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addBlock({21, 0, 0, 0}, 1.0f).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addBlock({3, int64_t{1} << 60, 0, 0}, 1.0f).error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(t.addDelta({INT64_MIN, 0, 0}, 1.0f).error().kind, ErrorKind::kOutOfRange);
  const std::vector<float> three(3, 1.0f);
  EXPECT_EQ(t.addPatch({0, 0, 0, 2, 2, 1}, three).error().kind, ErrorKind::kInvalidArgument);
  std::vector<float> four(4, 1.0f);
  four[2] = NAN;
  EXPECT_EQ(t.addPatch({0, 0, 0, 2, 2, 1}, four).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(t.addPatch({0, 0, 0, 512, 512, 512}, three).error().kind, ErrorKind::kOutOfRange);
  EXPECT_FALSE(t.block({22, 0, 0, 0}).ok());
  EXPECT_FALSE(t.block({-1, 0, 0, 0}).ok());
  // Nothing refused changed the tree, not even its extent.
  EXPECT_EQ(t.nodeCount(), 1u);
  EXPECT_EQ(t.observedCount(), 0);
  EXPECT_EQ(t.rootLevel(), WaveletOctree::kMinRootLevel);
  EXPECT_FALSE((WaveletOctreeOptions{0.0, 21, 7.0f}.validate().ok()));
  EXPECT_FALSE((WaveletOctreeOptions{0.05, 1, 7.0f}.validate().ok()));
  EXPECT_FALSE((WaveletOctreeOptions{0.05, 22, 7.0f}.validate().ok()));
  EXPECT_FALSE((WaveletOctreeOptions{0.05, 21, -1.0f}.validate().ok()));
  EXPECT_FALSE((WaveletOctreeOptions{0.05, 21, NAN}.validate().ok()));
  EXPECT_TRUE(WaveletOctreeOptions{}.validate().ok());
}

}  // namespace
}  // namespace tessera
