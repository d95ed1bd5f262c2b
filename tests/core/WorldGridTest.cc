#include "core/WorldGrid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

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

// addRuns is add() per cell, with fewer lookups: the same values, chunks and dirty
// marks for random runs across chunk boundaries and negative indices, with zeros
// (no chunk made for them), infinities (the clamp) and cells seen before.
TEST(WorldGrid, AddRunsEqualsAddingCellByCell) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> len(1, 150), gap(0, 40), kind(0, 9);
  std::uniform_real_distribution<float> value(-9.0f, 9.0f);
  WorldGrid runs_grid(0.05), cell_grid(0.05);
  for (int round = 0; round < 3; ++round) {
    std::vector<CellRun> runs;
    std::vector<float> values;
    for (int64_t iy = -150; iy < 140; iy += 1 + gap(rng) / 10) {
      for (int64_t x = -200 + gap(rng); x < 200;) {
        const int n = len(rng);
        runs.push_back({iy, x, x + n, values.size()});
        for (int k = 0; k < n; ++k) {
          const int t = kind(rng);
          values.push_back(t < 3 ? 0.0f : t == 3 ? INFINITY : t == 4 ? -INFINITY : value(rng));
        }
        x += n + gap(rng);
      }
    }
    // A band of zeros only, far away: no chunk.
    runs.push_back({1000, 1000, 1100, values.size()});
    values.insert(values.end(), 100, 0.0f);
    uint64_t nonzero = 0;
    for (const CellRun& r : runs)
      for (int64_t ix = r.x0; ix < r.x1; ++ix) {
        const float d = values[r.offset + static_cast<size_t>(ix - r.x0)];
        cell_grid.add(ix, r.iy, d, 7.0f);
        nonzero += d != 0.0f;
      }
    EXPECT_EQ(runs_grid.addRuns(runs.data(), runs.size(), values.data(), 7.0f), nonzero);
    EXPECT_EQ(runs_grid.takeDirty(), cell_grid.takeDirty());
  }
  ASSERT_EQ(runs_grid.chunkCount(), cell_grid.chunkCount());
  EXPECT_EQ(runs_grid.findChunk(WorldGrid::ChunkOf(1000, 1000)), nullptr);
  cell_grid.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
    const WorldGrid::Chunk* other = runs_grid.findChunk(k);
    ASSERT_NE(other, nullptr);
    for (size_t i = 0; i < c.size(); ++i) {
      if (std::isnan(c[i])) {
        EXPECT_TRUE(std::isnan((*other)[i])) << "chunk " << k.cx << "," << k.cy << " cell " << i;
      } else {
        EXPECT_EQ((*other)[i], c[i]) << "chunk " << k.cx << "," << k.cy << " cell " << i;
      }
    }
  });
}

TEST(WorldGrid, AddRunsOfNothingChangesNothing) {
  WorldGrid g(0.05);
  EXPECT_EQ(g.addRuns(nullptr, 0, nullptr, 7.0f), 0u);
  const std::vector<float> zeros(64, 0.0f);
  const CellRun r{5, -10, 54, 0};
  EXPECT_EQ(g.addRuns(&r, 1, zeros.data(), 7.0f), 0u);
  EXPECT_EQ(g.chunkCount(), 0u);
  EXPECT_TRUE(g.takeDirty().empty());
}

}  // namespace
}  // namespace tessera
