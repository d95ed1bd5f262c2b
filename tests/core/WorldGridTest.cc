#include "core/WorldGrid.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

TEST(WorldGrid, UnknownUntilObserved) {
  WorldGrid g(0.05);
  EXPECT_TRUE(std::isnan(g.get(0, 0)));
  EXPECT_EQ(g.chunkCount(), 0u);
  g.add(3, 4, 0.0f, 7.0f);  // a zero update carries no information
  EXPECT_TRUE(std::isnan(g.get(3, 4)));
  EXPECT_EQ(g.chunkCount(), 0u);
}

TEST(WorldGrid, AddsAndClamps) {
  WorldGrid g(0.05);
  g.add(3, 4, 2.5f, 7.0f);
  EXPECT_FLOAT_EQ(g.get(3, 4), 2.5f);
  g.add(3, 4, 6.0f, 7.0f);
  EXPECT_FLOAT_EQ(g.get(3, 4), 7.0f);
  g.add(3, 4, -20.0f, 7.0f);
  EXPECT_FLOAT_EQ(g.get(3, 4), -7.0f);
  EXPECT_TRUE(std::isnan(g.get(4, 4)));  // neighbours untouched
}

TEST(WorldGrid, NegativeIndicesMapToTheirOwnChunks) {
  EXPECT_EQ(WorldGrid::ChunkOf(-1, -1), (ChunkKey{-1, -1}));
  EXPECT_EQ(WorldGrid::ChunkOf(-64, 63), (ChunkKey{-1, 0}));
  EXPECT_EQ(WorldGrid::ChunkOf(-65, 64), (ChunkKey{-2, 1}));
  WorldGrid g(0.1);
  g.add(-1, -1, 1.0f, 7.0f);
  g.add(0, 0, -1.0f, 7.0f);
  EXPECT_FLOAT_EQ(g.get(-1, -1), 1.0f);
  EXPECT_FLOAT_EQ(g.get(0, 0), -1.0f);
  EXPECT_EQ(g.chunkCount(), 2u);
  const CellBounds b = g.bounds();
  EXPECT_EQ(b.min_x, -64);
  EXPECT_EQ(b.min_y, -64);
  EXPECT_EQ(b.max_x, 64);
  EXPECT_EQ(b.max_y, 64);
}

TEST(WorldGrid, CellIndexOfFloorsTowardsMinusInfinity) {
  WorldGrid g(0.05);
  EXPECT_EQ(g.cellIndexOf(0.0), 0);
  EXPECT_EQ(g.cellIndexOf(0.049), 0);
  EXPECT_EQ(g.cellIndexOf(0.051), 1);
  EXPECT_EQ(g.cellIndexOf(-0.001), -1);
}

TEST(WorldGrid, DirtyChunksAreReportedOnce) {
  WorldGrid g(0.05);
  g.add(0, 0, 1.0f, 7.0f);
  g.add(100, 0, 1.0f, 7.0f);
  g.add(1, 1, 1.0f, 7.0f);
  const auto d = g.takeDirty();
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0], (ChunkKey{0, 0}));
  EXPECT_EQ(d[1], (ChunkKey{1, 0}));
  EXPECT_TRUE(g.takeDirty().empty());
}

TEST(WorldGrid, SetChunkReplacesValues) {
  WorldGrid g(0.05);
  std::vector<float> v(WorldGrid::kChunkCells * WorldGrid::kChunkCells, WorldGrid::kUnknown);
  v[5 * WorldGrid::kChunkCells + 7] = -3.0f;
  g.setChunk({2, -1}, v.data());
  EXPECT_FLOAT_EQ(g.get(2 * 64 + 7, -64 + 5), -3.0f);
  EXPECT_TRUE(std::isnan(g.get(2 * 64 + 8, -64 + 5)));
}

}  // namespace
}  // namespace tessera
