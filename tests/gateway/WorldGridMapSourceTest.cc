#include "gateway/WorldGridMapSource.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace tessera {
namespace {

constexpr float kSourceClamp = 50.0f;

TEST(WorldGridMapSource, ReadLevelIsTheMeanOfObservedCells) {
  WorldGridMapSource s(0.05);
  s.add(0, 0, 1.0f, kSourceClamp);
  s.add(1, 0, 3.0f, kSourceClamp);
  s.add(1, 1, -2.0f, kSourceClamp);  // block (0, 0) of level 1: mean of 1, 3, -2 (one unknown)
  s.add(-1, -1, 4.0f, kSourceClamp);  // block (-1, -1) of level 1 (floor), alone
  std::vector<float> out(4);
  ASSERT_TRUE(s.readLevel(1, {-1, -1, 1, 1}, out.data()).ok());
  // Row 0 is the south row (block y = -1).
  EXPECT_FLOAT_EQ(out[0], 4.0f);  // (-1, -1)
  EXPECT_TRUE(std::isnan(out[1]));  // (0, -1)
  EXPECT_TRUE(std::isnan(out[2]));  // (-1, 0)
  EXPECT_FLOAT_EQ(out[3], 2.0f / 3.0f);  // (0, 0)
  // Level 0 is the cells themselves.
  std::vector<float> cells(2 * 2);
  ASSERT_TRUE(s.readLevel(0, {0, 0, 2, 2}, cells.data()).ok());
  EXPECT_FLOAT_EQ(cells[0], 1.0f);
  EXPECT_FLOAT_EQ(cells[1], 3.0f);
  EXPECT_TRUE(std::isnan(cells[2]));
  EXPECT_FLOAT_EQ(cells[3], -2.0f);
  // A huge level: one block holds the whole map.
  float all = 0;
  ASSERT_TRUE(s.readLevel(40, {-1, -1, 0, 0}, &all).ok());
  EXPECT_FLOAT_EQ(all, 4.0f);  // only (-1, -1) is at negative coordinates
  ASSERT_TRUE(s.readLevel(40, {0, 0, 1, 1}, &all).ok());
  EXPECT_FLOAT_EQ(all, 2.0f / 3.0f);
}

TEST(WorldGridMapSource, ReadLevelErrors) {
  WorldGridMapSource s(0.05);
  float v = 0;
  EXPECT_EQ(s.readLevel(-1, {0, 0, 1, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(s.readLevel(41, {0, 0, 1, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(s.readLevel(0, {0, 0, 0, 1}, &v).error().kind, ErrorKind::kInvalidArgument);
  ASSERT_TRUE(s.readLevel(0, {INT64_MAX - 1, INT64_MIN, INT64_MAX, INT64_MIN + 1}, &v).ok());  // far away: unknown
  EXPECT_TRUE(std::isnan(v));
}

TEST(WorldGridMapSource, BoundsAreObservedCells) {
  WorldGridMapSource s(0.1);
  EXPECT_TRUE(s.bounds().empty());
  s.add(5, -3, 1.0f, kSourceClamp);
  CellBounds b = s.bounds();
  EXPECT_EQ(b.min_x, 5);
  EXPECT_EQ(b.max_x, 6);
  EXPECT_EQ(b.min_y, -3);
  EXPECT_EQ(b.max_y, -2);
  s.add(-10, 7, 0.0f, kSourceClamp);  // a zero delta observes nothing
  EXPECT_EQ(s.bounds().min_x, 5);
  s.apply({-10, 0, 100, 20}, [](WorldGrid& g) { g.add(99, 19, 1.0f, kSourceClamp); });
  b = s.bounds();
  EXPECT_EQ(b.max_x, 100);
  EXPECT_EQ(b.max_y, 20);
  EXPECT_EQ(b.min_x, 5);
}

TEST(WorldGridMapSource, VersionsAndChangeLog) {
  WorldGridMapSourceOptions o;
  o.change_log_entries = 3;
  WorldGridMapSource s(0.1, o);
  EXPECT_EQ(s.version(), 0u);
  EXPECT_TRUE(s.changesSince(0).regions.empty());
  EXPECT_FALSE(s.changesSince(0).everything);
  s.add(1, 2, 1.0f, kSourceClamp);                                // v1
  s.apply({10, 10, 20, 30}, [](WorldGrid& g) { g.add(12, 12, 1.0f, kSourceClamp); });  // v2
  std::vector<float> chunk(WorldGrid::kChunkCells * WorldGrid::kChunkCells, 0.5f);
  s.setChunk({1, -1}, chunk.data());  // v3: cells [64, 128) x [-64, 0)
  EXPECT_EQ(s.version(), 3u);
  MapChanges c = s.changesSince(1);
  EXPECT_EQ(c.version, 3u);
  EXPECT_FALSE(c.everything);
  ASSERT_EQ(c.regions.size(), 2u);
  bool saw_chunk = false, saw_rect = false;
  for (const CellBounds& r : c.regions) {
    saw_chunk |= r.min_x == 64 && r.max_x == 128 && r.min_y == -64 && r.max_y == 0;
    saw_rect |= r.min_x == 10 && r.max_x == 20 && r.min_y == 10 && r.max_y == 30;
  }
  EXPECT_TRUE(saw_chunk);
  EXPECT_TRUE(saw_rect);
  EXPECT_EQ(s.changesSince(0).regions.size(), 3u);  // the log still holds v1
  s.add(0, 0, 1.0f, kSourceClamp);  // v4: v1 falls out of the log
  EXPECT_TRUE(s.changesSince(0).everything);
  EXPECT_FALSE(s.changesSince(1).everything);  // v2..v4 are kept
  EXPECT_EQ(s.changesSince(1).regions.size(), 3u);
  EXPECT_TRUE(s.changesSince(4).regions.empty());
  EXPECT_TRUE(s.changesSince(99).regions.empty());
}

TEST(WorldGridMapSource, Status) {
  WorldGridMapSource s(0.1);
  EXPECT_TRUE(s.status().is_object());
  s.setStatus({{"samples_fused", 3}});
  EXPECT_EQ(s.status().at("samples_fused"), 3);
  EXPECT_DOUBLE_EQ(s.cellSize(), 0.1);
}

// Every level (cells, the per-chunk pyramid, and beyond the chunk) against brute force.
TEST(WorldGridMapSource, EveryLevelMatchesBruteForce) {
  WorldGridMapSource s(0.05);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pos(-300, 300);
  std::uniform_real_distribution<float> val(-5.0f, 5.0f);
  for (int i = 0; i < 3000; ++i) s.add(pos(rng), pos(rng), val(rng), kSourceClamp);
  s.apply({-40, -40, 40, 40}, [&](WorldGrid& g) {
    for (int y = -40; y < 40; y += 3) g.add(y, -y, val(rng), kSourceClamp);
  });
  for (int level = 0; level <= 9; ++level) {
    const int64_t b = int64_t{1} << level;
    const CellBounds blocks{-320 / b - 1, -320 / b - 1, 320 / b + 1, 320 / b + 1};
    const int64_t w = blocks.max_x - blocks.min_x, h = blocks.max_y - blocks.min_y;
    std::vector<float> got(static_cast<size_t>(w * h));
    ASSERT_TRUE(s.readLevel(level, blocks, got.data()).ok());
    s.read([&](const WorldGrid& g) {
      for (int64_t by = 0; by < h; ++by)
        for (int64_t bx = 0; bx < w; ++bx) {
          double sum = 0;
          int n = 0;
          for (int64_t y = (blocks.min_y + by) * b; y < (blocks.min_y + by + 1) * b; ++y)
            for (int64_t x = (blocks.min_x + bx) * b; x < (blocks.min_x + bx + 1) * b; ++x) {
              const float v = g.get(x, y);
              if (!std::isnan(v)) {
                sum += v;
                ++n;
              }
            }
          const float v = got[static_cast<size_t>(by * w + bx)];
          if (n == 0) {
            ASSERT_TRUE(std::isnan(v)) << level << " " << bx << "," << by;
          } else {
            ASSERT_NEAR(v, sum / n, 1e-4) << level << " " << bx << "," << by;
          }
        }
    });
  }
}

}  // namespace
}  // namespace tessera
