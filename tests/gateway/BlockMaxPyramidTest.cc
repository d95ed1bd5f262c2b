// The coarse levels' block maxima (gateway/BlockMaxPyramid.h), hand-computed.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "gateway/BlockMaxPyramid.h"

namespace tessera {
namespace {

constexpr int kCells = BlockMaxPyramid::kChunkCells;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::vector<float> Chunk(float fill) { return std::vector<float>(kCells * kCells, fill); }

float Read(const BlockMaxPyramid& p, int level, int64_t bx, int64_t by) {
  float v = 0.0f;
  EXPECT_TRUE(p.read(level, {bx, by, bx + 1, by + 1}, &v).ok());
  return v;
}

TEST(BlockMaxPyramid, AWallCellIsTheMaximumOfEveryBlockAboveIt) {
  BlockMaxPyramid p;
  std::vector<float> c = Chunk(-2.0f);
  c[37 * kCells + 21] = 3.5f;  // cell (21, 37) of chunk (0, 0)
  p.setChunk({0, 0}, c.data());
  // Level l's block holding it: (21 >> l, 37 >> l); its neighbours stay free.
  for (int level = 2; level <= 6; ++level) {
    EXPECT_EQ(Read(p, level, 21 >> level, 37 >> level), 3.5f) << "level " << level;
    if (level < 6) {
      EXPECT_EQ(Read(p, level, (21 >> level) + 1, 37 >> level), -2.0f) << "level " << level;
    }
  }
  for (int level = 7; level <= 40; ++level) EXPECT_EQ(Read(p, level, 0, 0), 3.5f) << "level " << level;
  // Blocks with no observed cell: NaN.
  EXPECT_TRUE(std::isnan(Read(p, 6, 1, 0)));
  EXPECT_TRUE(std::isnan(Read(p, 7, -1, 0)));
  EXPECT_TRUE(std::isnan(Read(p, 3, 8, 0)));  // the next chunk's first level-3 block
}

TEST(BlockMaxPyramid, UnobservedCellsDoNotCountAndAClearedWallLowersTheMaximum) {
  BlockMaxPyramid p;
  std::vector<float> c = Chunk(kNaN);
  c[0] = -1.0f;
  c[5 * kCells + 5] = 2.0f;
  p.setChunk({-1, -1}, c.data());
  EXPECT_EQ(Read(p, 2, -16, -16), -1.0f);  // cells 0..3 x 0..3 of chunk (-1, -1): only cell 0
  EXPECT_EQ(Read(p, 3, -8, -8), 2.0f);      // cells 0..7: both
  EXPECT_TRUE(std::isnan(Read(p, 2, -15, -16)));
  EXPECT_EQ(Read(p, 6, -1, -1), 2.0f);
  EXPECT_EQ(Read(p, 9, -1, -1), 2.0f);  // floor(-1 / 8) = -1
  c[5 * kCells + 5] = -0.5f;                 // the wall is cleared: recomputed from the cells
  p.setChunk({-1, -1}, c.data());
  EXPECT_EQ(Read(p, 3, -8, -8), -0.5f);
  EXPECT_EQ(Read(p, 9, -1, -1), -0.5f);
}

TEST(BlockMaxPyramid, UpperLevelsCombineChunksAcrossTheOrigin) {
  BlockMaxPyramid p;
  std::vector<float> a = Chunk(-3.0f), b = Chunk(1.0f), d = Chunk(6.0f);
  p.setChunk({-1, 0}, a.data());
  p.setChunk({0, 0}, b.data());
  p.setChunk({5, -7}, d.data());
  // Level 7: chunks (-2..-1, 0..1) and (0..1, 0..1) are different blocks.
  EXPECT_EQ(Read(p, 7, -1, 0), -3.0f);
  EXPECT_EQ(Read(p, 7, 0, 0), 1.0f);
  EXPECT_EQ(Read(p, 7, 2, -4), 6.0f);
  // Level 10 (8 x 8 chunks): (-1, 0) -> (-1, 0), (0, 0) and (5, -7) -> (0, 0) and (0, -1).
  EXPECT_EQ(Read(p, 10, -1, 0), -3.0f);
  EXPECT_EQ(Read(p, 10, 0, 0), 1.0f);
  EXPECT_EQ(Read(p, 10, 0, -1), 6.0f);
  // Level 40: blocks still split at the origin (floor), as MapSource's do.
  EXPECT_EQ(Read(p, 40, -1, 0), -3.0f);
  EXPECT_EQ(Read(p, 40, 0, 0), 1.0f);
  EXPECT_EQ(Read(p, 40, 0, -1), 6.0f);
  // A region read over several chunks: level 5 blocks along row 0, across the origin.
  std::vector<float> row(6);
  ASSERT_TRUE(p.read(5, {-3, 0, 3, 1}, row.data()).ok());
  EXPECT_TRUE(std::isnan(row[0]));  // chunk (-2, 0): none
  EXPECT_EQ(row[1], -3.0f);
  EXPECT_EQ(row[2], -3.0f);
  EXPECT_EQ(row[3], 1.0f);
  EXPECT_EQ(row[4], 1.0f);
  EXPECT_TRUE(std::isnan(row[5]));
  p.clear();
  EXPECT_TRUE(std::isnan(Read(p, 40, 0, -1)));
  EXPECT_TRUE(std::isnan(Read(p, 7, 0, 0)));
  EXPECT_EQ(p.chunkCount(), 0u);
}

TEST(BlockMaxPyramid, RefusesLevelsItDoesNotKeepAndEmptyRegions) {
  BlockMaxPyramid p;
  float v;
  EXPECT_EQ(p.read(1, {0, 0, 1, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(p.read(41, {0, 0, 1, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(p.read(4, {0, 0, 0, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  // Far beyond any chunk: unobserved, not an error.
  EXPECT_TRUE(p.read(3, {INT64_MAX / 2, 0, INT64_MAX / 2 + 1, 1}, &v).ok());
  EXPECT_TRUE(std::isnan(v));
}

}  // namespace
}  // namespace tessera
