// The direction tables by beam geometry (fusion/cpu/BeamDirections.h): what they hold,
// that a cache builds each geometry once for every warp that shares it, and that
// warps sharing one give the cells of warps with their own.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include "fusion/CpuWarp.h"
#include "fusion/cpu/BeamDirections.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using cpu::BeamDirectionCache;
using cpu::BeamDirections;

TEST(BeamDirections, HoldTheEdgesSlotsAndSumsOfTheGeometry) {
  // Three beams of 10° with 6° footprints, clockwise: the frame numbers them
  // counter-clockwise about the middle of the field of view.
  const BeamDirections d = BeamDirections::Of({0.3, -10.0 * M_PI / 180, 3, 6.0 * M_PI / 180});
  const double inc = 10.0 * M_PI / 180, hw = 3.0 * M_PI / 180;
  EXPECT_DOUBLE_EQ(d.inc, inc);
  EXPECT_DOUBLE_EQ(d.half_width, hw);
  EXPECT_DOUBLE_EQ(d.first_centre, -inc);
  ASSERT_EQ(d.lo_edge.size(), 3u);
  ASSERT_EQ(d.slot.size(), 4u);
  for (int j = 0; j < 3; ++j) {
    const double c = (j - 1) * inc;
    EXPECT_NEAR(d.lo_edge[j].x, std::cos(c - hw), 1e-15);
    EXPECT_NEAR(d.lo_edge[j].y, std::sin(c - hw), 1e-15);
    EXPECT_NEAR(d.hi_edge[j].x, std::cos(c + hw), 1e-15);
    EXPECT_NEAR(d.hi_edge[j].y, std::sin(c + hw), 1e-15);
  }
  for (int b = 0; b <= 3; ++b) EXPECT_NEAR(d.slot[b].y, std::sin((b - 1.5) * inc), 1e-15);
  EXPECT_DOUBLE_EQ(d.reciprocal[0], 0.0);
  EXPECT_DOUBLE_EQ(d.reciprocal[3], 1.0 / 3);
  double sum_x = 0.0, sum_y = 0.0;
  for (int j = 0; j < 3; ++j) {
    const double c = (j - 1) * inc;
    sum_x += std::cos(c - hw) - std::cos(c + hw);
    sum_y += std::sin(c - hw) - std::sin(c + hw);
  }
  EXPECT_NEAR(d.edge_sum[3].x, sum_x, 1e-15);
  EXPECT_NEAR(d.edge_sum[3].y, sum_y, 1e-15);
  EXPECT_TRUE(d.isFor({0.0, -10.0 * M_PI / 180, 3, 6.0 * M_PI / 180}));  // the first angle is not part of it
  EXPECT_FALSE(d.isFor({0.3, -10.0 * M_PI / 180, 4, 6.0 * M_PI / 180}));
}

TEST(BeamDirectionCache, BuildsEachGeometryOnceAndKeepsTheRecentOnes) {
  BeamDirectionCache cache(2);
  const BeamGeometry a{-M_PI / 2, M_PI / 360, 361, M_PI / 360}, b{-M_PI, M_PI / 180, 360, M_PI / 180},
      c{-2.0, 0.004, 1000, 0.004};
  const auto first = cache.get(a);
  EXPECT_EQ(cache.get(a), first);
  EXPECT_EQ(cache.built(), 1u);
  cache.get(b);
  EXPECT_EQ(cache.get(a), first);  // a is the most recent now
  cache.get(c);                    // evicts b, the least recently used
  EXPECT_EQ(cache.built(), 3u);
  EXPECT_EQ(cache.get(a), first);
  cache.get(b);
  EXPECT_EQ(cache.built(), 4u);
  EXPECT_TRUE(first->isFor(a));
}

TEST(BeamDirectionCache, ThreadsAskingAtOnceShareOneTable) {
  BeamDirectionCache cache;
  const BeamGeometry g{-M_PI / 2, M_PI / 360, 361, M_PI / 360};
  std::vector<std::shared_ptr<const BeamDirections>> got(8);
  std::vector<std::thread> threads;
  for (size_t k = 0; k < got.size(); ++k) threads.emplace_back([&, k] { got[k] = cache.get(g); });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(cache.built(), 1u);
  for (const auto& d : got) EXPECT_EQ(d, got[0]);
}

TEST(BeamDirectionCache, WarpsSharingOneGiveTheCellsOfWarpsWithTheirOwn) {
  // Two sensor models of different geometry warped in turn by two warps, as fusion's
  // lanes do: with one cache, each geometry's tables are built once.
  const PolarModel sick = testing::SyntheticScan();
  PolarModel lidar({-M_PI, M_PI / 180, 360, M_PI / 180}, {0.0, 0.05, 100});
  for (int b = 0; b < 360; ++b)
    for (int i = 0; i < 60 + b % 40; ++i) lidar.at(b, i) = -1.5f;
  auto shared = std::make_shared<BeamDirectionCache>();
  CpuWarpOptions with;
  with.thread_count = 1;
  with.directions = shared;
  CpuWarpOptions own;
  own.thread_count = 1;
  CpuWarp lane0(with), lane1(with), reference(own);
  const Pose2 pose{1.2, -0.4, 0.3};
  const CellBounds clip{-300, -300, 300, 300};
  for (int k = 0; k < 6; ++k) {
    const PolarModel& m = k % 2 == 0 ? sick : lidar;
    CpuWarp& lane = k % 3 == 0 ? lane0 : lane1;
    SparsePatch a, b;
    ASSERT_TRUE(lane.warpSparse(m, pose, clip, 0.05, a).ok());
    ASSERT_TRUE(reference.warpSparse(m, pose, clip, 0.05, b).ok());
    ASSERT_EQ(a.values.size(), b.values.size());
    ASSERT_GT(a.values.size(), 1000u);
    for (size_t i = 0; i < a.values.size(); ++i) ASSERT_EQ(a.values[i], b.values[i]) << "warp " << k << " cell " << i;
  }
  EXPECT_EQ(shared->built(), 2u);
}

}  // namespace
}  // namespace tessera
