#include "fusion/OccupancyRaster.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/LogOdds.h"

namespace tessera {
namespace {

TEST(OccupancyRaster, PercentFollowsTheRosConvention) {
  EXPECT_EQ(OccupancyPercent(NAN), -1);
  EXPECT_EQ(OccupancyPercent(0.0f), 50);
  EXPECT_EQ(OccupancyPercent(7.0f), 100);  // p = 0.99909
  EXPECT_EQ(OccupancyPercent(-7.0f), 0);
  EXPECT_EQ(OccupancyPercent(INFINITY), 100);
  EXPECT_EQ(OccupancyPercent(-INFINITY), 0);
  // The threshold table agrees with round(100 p) away from the rounding ties.
  for (float l = -8.0f; l <= 8.0f; l += 0.001f) {
    const double x = 100.0 * ProbabilityFromLogOdds(l);
    if (std::abs(x - std::floor(x) - 0.5) < 1e-6) continue;
    ASSERT_EQ(OccupancyPercent(l), static_cast<int8_t>(std::lround(x))) << l;
  }
}

TEST(OccupancyRaster, RasterRowsStartAtTheOriginAndUnknownIsMinusOne) {
  WorldGrid g(0.1);
  g.add(-3, 2, 5.0f, 7.0f);
  g.add(70, 2, -5.0f, 7.0f);  // another chunk
  const CellBounds win{-5, 0, 75, 4};  // 80 x 4 cells across two chunks
  const auto r = RasterizeOccupancy(g, win);
  ASSERT_EQ(r.size(), 320u);
  EXPECT_EQ(r[2 * 80 + 2], 99);   // (-3, 2): p(5) = 0.9933
  EXPECT_EQ(r[2 * 80 + 75], 1);   // (70, 2)
  EXPECT_EQ(r[0], -1);
}

TEST(OccupancyRaster, ChunkUpdatesMatchAFullRasterAndReportChanges) {
  WorldGrid g(0.1);
  const CellBounds win{-32, -32, 96, 32};  // 128 x 64
  auto r = RasterizeOccupancy(g, win);
  g.add(5, 5, 2.0f, 7.0f);
  g.add(200, 5, 2.0f, 7.0f);  // outside the window
  bool changed = false;
  const RasterRect rect = UpdateRasterChunk(g, win, WorldGrid::ChunkOf(5, 5), r, &changed);
  EXPECT_TRUE(changed);
  EXPECT_EQ(rect, (RasterRect{32, 32, 64, 32}));  // chunk (0,0) clipped to the window's top
  EXPECT_EQ(r, RasterizeOccupancy(g, win));
  UpdateRasterChunk(g, win, WorldGrid::ChunkOf(5, 5), r, &changed);
  EXPECT_FALSE(changed);
  EXPECT_EQ(UpdateRasterChunk(g, win, WorldGrid::ChunkOf(200, 5), r, &changed).width, 0);
}

TEST(OccupancyRaster, ChangedBlocksAndCrops) {
  std::vector<int8_t> a(100 * 50, -1), b = a;
  b[10 * 100 + 70] = 42;
  const auto blocks = ChangedBlocks(a, b, 100, 50, 64);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_EQ(blocks[0], (RasterRect{64, 0, 36, 50}));
  const auto crop = CropRaster(b, 100, blocks[0]);
  EXPECT_EQ(crop.size(), 36u * 50u);
  EXPECT_EQ(crop[10 * 36 + 6], 42);
}

}  // namespace
}  // namespace tessera
