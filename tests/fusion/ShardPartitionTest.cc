#include "fusion/ShardPartition.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/IntegerDivision.h"

namespace tessera {
namespace {

ShardPartition Shard(int index, int count, int super_tile_chunks = 8) {
  return ShardPartition(ShardPartitionOptions{index, count, super_tile_chunks});
}

TEST(ShardPartition, ValidateRefusesIndicesCountsAndTilesOutOfRange) {
  EXPECT_TRUE((ShardPartitionOptions{0, 1, 8}).validate().ok());
  EXPECT_TRUE((ShardPartitionOptions{255, 256, 1}).validate().ok());
  for (const ShardPartitionOptions& o : {ShardPartitionOptions{0, 0, 8}, ShardPartitionOptions{0, 257, 8},
                                         ShardPartitionOptions{-1, 2, 8}, ShardPartitionOptions{2, 2, 8},
                                         ShardPartitionOptions{0, 2, 0}, ShardPartitionOptions{0, 2, 65537}}) {
    const Status s = o.validate();
    ASSERT_FALSE(s.ok()) << o.shard_index << "/" << o.shard_count << " tile " << o.super_tile_chunks;
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  }
  EXPECT_EQ((ShardPartitionOptions{2, 2, 8}).validate().error().message, "shard index must be in [0, 2), got 2");
  EXPECT_EQ((ShardPartitionOptions{0, 300, 8}).validate().error().message, "shard count must be in [1, 256], got 300");
}

TEST(ShardPartition, ParsesIOverN) {
  auto a = ParseShardPartition("1/3");
  ASSERT_TRUE(a.ok()) << a.error().ToString();
  EXPECT_EQ(a->shard_index, 1);
  EXPECT_EQ(a->shard_count, 3);
  EXPECT_EQ(a->super_tile_chunks, ShardPartitionOptions{}.super_tile_chunks);
  auto b = ParseShardPartition("255/256");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->shard_index, 255);
  EXPECT_TRUE(ParseShardPartition("0/1").ok());
}

TEST(ShardPartition, ParseRefusesWhatIsNotIOverN) {
  for (const std::string text : {"", "1", "/", "1/", "/2", "a/b", "1/2/3", " 0/2", "0/2 ", "0 /2", "+0/2", "0/+2",
                                 "-1/2", "0/-2", "0x1/2", "1.0/2", "99999999999/2"}) {
    auto p = ParseShardPartition(text);
    ASSERT_FALSE(p.ok()) << "'" << text << "'";
    EXPECT_EQ(p.error().kind, ErrorKind::kParse) << text;
    EXPECT_NE(p.error().message.find("is not I/N"), std::string::npos) << p.error().message;
  }
  for (const std::string text : {"2/2", "5/3", "0/0", "0/257"}) {
    auto p = ParseShardPartition(text);
    ASSERT_FALSE(p.ok()) << text;
    EXPECT_EQ(p.error().kind, ErrorKind::kInvalidArgument) << text;
  }
  EXPECT_EQ(ParseShardPartition("2/2").error().message, "shard '2/2': shard index must be in [0, 2), got 2");
}

// The documented hash (fusion/ShardPartition.h), for implementations elsewhere to
// check theirs against. Key 0 is SplitMix64's first output from seed 0.
TEST(ShardPartition, TheHashIsTheDocumentedOne) {
  EXPECT_EQ(SuperTileHash(0, 0), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(SuperTileHash(-1, 0), 0x219FC13D6BC5B015ull);
  EXPECT_EQ(SuperTileHash(3, -7), 0xD5DE7AD5FDDAA2B3ull);
  EXPECT_EQ(SuperTileHash(INT32_MIN, INT32_MAX), 0x19391B556C959740ull);
  EXPECT_EQ(ShardOfSuperTile(3, -7, 5), static_cast<int>(0xD5DE7AD5FDDAA2B3ull % 5));
  EXPECT_EQ(ShardOfSuperTile(3, -7, 1), 0);
}

TEST(ShardPartition, EveryChunkHasExactlyOneOwnerAndItIsTheSameEachTime) {
  for (int count = 1; count <= 8; ++count)
    for (int tile : {1, 3, 8}) {
      std::vector<ShardPartition> shards;
      for (int i = 0; i < count; ++i) shards.push_back(Shard(i, count, tile));
      const ShardPartition again = Shard(0, count, tile);
      for (int32_t cy = -40; cy < 40; ++cy)
        for (int32_t cx = -40; cx < 40; ++cx) {
          const ChunkKey k{cx, cy};
          int owners = 0, owner = -1;
          for (int i = 0; i < count; ++i)
            if (shards[static_cast<size_t>(i)].ownsChunk(k)) ++owners, owner = i;
          ASSERT_EQ(owners, 1) << "chunk (" << cx << ", " << cy << ") of " << count << " shards, tile " << tile;
          ASSERT_EQ(owner, shards[0].shardOfChunk(k));
          ASSERT_EQ(owner, again.shardOfChunk(k));
        }
    }
}

TEST(ShardPartition, SharesAreEvenForTwoToEightShards) {
  for (int count = 2; count <= 8; ++count) {
    const ShardPartition p = Shard(0, count, 1);  // one chunk per super-tile: chunk keys are tile keys
    std::vector<int> owned(static_cast<size_t>(count), 0);
    int total = 0;
    for (int32_t cy = -128; cy < 128; ++cy)
      for (int32_t cx = -128; cx < 128; ++cx, ++total) ++owned[static_cast<size_t>(p.shardOfChunk({cx, cy}))];
    for (int i = 0; i < count; ++i) {
      const double share = static_cast<double>(owned[static_cast<size_t>(i)]) / total;
      EXPECT_NEAR(share * count, 1.0, 0.03) << "shard " << i << " of " << count;
    }
  }
}

// Chunk -1 is in super-tile -1, not 0: floor division, as for cells and chunks.
TEST(ShardPartition, NegativeCoordinatesFloorToTheirSuperTile) {
  const ShardPartition p = Shard(0, 7, 8);
  EXPECT_EQ(p.shardOfChunk({-1, -1}), ShardOfSuperTile(-1, -1, 7));
  EXPECT_EQ(p.shardOfChunk({-8, 0}), ShardOfSuperTile(-1, 0, 7));
  EXPECT_EQ(p.shardOfChunk({-9, 7}), ShardOfSuperTile(-2, 0, 7));
  EXPECT_EQ(p.shardOfChunk({7, -8}), ShardOfSuperTile(0, -1, 7));
  EXPECT_EQ(p.shardOfChunk({8, 15}), ShardOfSuperTile(1, 1, 7));
  // Cells: -1 is in chunk -1; -64 * 8 the first cell of super-tile -1.
  EXPECT_EQ(p.ownsCell(-1, -1), p.ownsChunk({-1, -1}));
  EXPECT_EQ(p.ownsCell(-512, 0), ShardOfSuperTile(-1, 0, 7) == 0);
  EXPECT_EQ(p.ownsCell(-513, 0), ShardOfSuperTile(-2, 0, 7) == 0);
  // The tiles differ, so a wrong rounding shows: (-1, -1), (0, 0) and (-2, 0) do not all agree.
  EXPECT_FALSE(ShardOfSuperTile(-1, -1, 7) == ShardOfSuperTile(0, 0, 7) &&
               ShardOfSuperTile(-2, 0, 7) == ShardOfSuperTile(0, 0, 7));
}

// The shards a rectangle of cells touches are those owning one of its chunks.
TEST(ShardPartition, ShardsTouchingAreTheOwnersOfTheChunksInTheBounds) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> corner(-3000, 3000), side(1, 1500);
  for (int count : {2, 3, 5, 8}) {
    std::vector<ShardPartition> shards;
    for (int i = 0; i < count; ++i) shards.push_back(Shard(i, count, 2));
    for (int trial = 0; trial < 200; ++trial) {
      CellBounds b;
      b.min_x = corner(rng), b.min_y = corner(rng);
      // Some thin, most wide; never empty (empty bounds are below).
      b.max_x = b.min_x + std::max<int64_t>(1, side(rng) / (trial % 3 == 0 ? 100 : 1));
      b.max_y = b.min_y + std::max<int64_t>(1, side(rng) / (trial % 2 ? 50 : 1));
      ShardSet expected;
      const ChunkKey lo = WorldGrid::ChunkOf(b.min_x, b.min_y), hi = WorldGrid::ChunkOf(b.max_x - 1, b.max_y - 1);
      for (int32_t cy = lo.cy; cy <= hi.cy; ++cy)
        for (int32_t cx = lo.cx; cx <= hi.cx; ++cx) expected.set(static_cast<size_t>(shards[0].shardOfChunk({cx, cy})));
      ASSERT_EQ(shards[0].shardsTouching(b), expected) << count << " shards, trial " << trial;
      for (size_t i = 0; i < shards.size(); ++i) ASSERT_EQ(shards[i].touches(b), expected.test(i)) << "shard " << i;
    }
    EXPECT_TRUE(shards[0].shardsTouching(CellBounds{}).none());
    EXPECT_TRUE(shards[0].shardsTouching(CellBounds{5, 5, 5, 9}).none());
    EXPECT_FALSE(shards[0].touches(CellBounds{}));
  }
}

// The clip keeps exactly the cells of owned chunks, each with its own value, and the
// shards' clips of one set of runs are disjoint and cover it.
TEST(ShardPartition, ClipRunsKeepsTheCellsOfOwnedChunksWithTheirValues) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int64_t> x0(-900, 900), len(1, 700);
  std::vector<CellRun> runs;
  size_t offset = 0;
  std::map<std::pair<int64_t, int64_t>, size_t> value_of;  // cell -> its value's index
  for (int64_t iy = -300; iy < 300; iy += 7) {
    int64_t x = x0(rng);
    for (int k = 0; k < 3; ++k) {
      const int64_t n = len(rng);
      runs.push_back({iy, x, x + n, offset});
      for (int64_t c = 0; c < n; ++c) value_of[{x + c, iy}] = offset + static_cast<size_t>(c);
      offset += static_cast<size_t>(n);
      x += n + len(rng) / 10;
    }
  }
  for (int count : {1, 2, 3}) {
    std::map<std::pair<int64_t, int64_t>, int> kept_by;  // cell -> shards keeping it
    for (int i = 0; i < count; ++i) {
      const ShardPartition p = Shard(i, count, 1);
      std::vector<CellRun> out;
      p.clipRuns(runs, out);
      for (size_t r = 0; r < out.size(); ++r) {
        const CellRun& c = out[r];
        ASSERT_LT(c.x0, c.x1);
        if (r > 0) {
          ASSERT_TRUE(out[r - 1].iy < c.iy || (out[r - 1].iy == c.iy && out[r - 1].x1 <= c.x0));
        }
        for (int64_t x = c.x0; x < c.x1; ++x) {
          ASSERT_TRUE(p.ownsCell(x, c.iy)) << x << ", " << c.iy;
          auto it = value_of.find({x, c.iy});
          ASSERT_NE(it, value_of.end()) << x << ", " << c.iy;
          ASSERT_EQ(c.offset + static_cast<size_t>(x - c.x0), it->second);
          ++kept_by[{x, c.iy}];
        }
      }
    }
    ASSERT_EQ(kept_by.size(), value_of.size()) << count << " shards";
    for (const auto& [cell, n] : kept_by) ASSERT_EQ(n, 1);
  }
}

// The bands a sharded fuser warps: rows of super-tiles, each from the bounds' left
// edge to the end of its last owned super-tile; every owned cell of the bounds in
// exactly one band, no band row without an owned cell, nothing outside the bounds.
TEST(ShardPartition, OwnedBandsHoldEveryOwnedCellOnceAndStartAtTheLeftEdge) {
  const int64_t tile = WorldGrid::kChunkCells;  // super-tiles of one chunk
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> corner(-300, 300), side(1, 400);
  std::vector<CellBounds> bands;
  for (int count : {2, 3, 5}) {
    for (int trial = 0; trial < 20; ++trial) {
      const ShardPartition p = Shard(trial % count, count, 1);
      const int64_t x0 = corner(rng), y0 = corner(rng);
      const CellBounds cells{x0, y0, x0 + side(rng), y0 + side(rng)};
      p.ownedBands(cells, bands);
      EXPECT_EQ(bands.empty(), !p.touches(cells));
      for (size_t b = 0; b < bands.size(); ++b) {
        const CellBounds& band = bands[b];
        ASSERT_FALSE(band.empty());
        EXPECT_EQ(band.min_x, cells.min_x);
        EXPECT_TRUE(band.min_y >= cells.min_y && band.max_x <= cells.max_x && band.max_y <= cells.max_y);
        // One row of super-tiles, bottom to top, ending in an owned one.
        EXPECT_EQ(FloorDiv(band.min_y, tile), FloorDiv(band.max_y - 1, tile));
        if (b > 0) {
          EXPECT_LE(bands[b - 1].max_y, band.min_y);
        }
        EXPECT_TRUE(p.ownsCell(band.max_x - 1, band.min_y));
      }
      for (int64_t iy = cells.min_y; iy < cells.max_y; ++iy)
        for (int64_t ix = cells.min_x; ix < cells.max_x; ++ix) {
          int in = 0;
          for (const CellBounds& band : bands)
            in += ix >= band.min_x && ix < band.max_x && iy >= band.min_y && iy < band.max_y ? 1 : 0;
          ASSERT_LE(in, 1) << ix << ", " << iy;
          if (p.ownsCell(ix, iy)) {
            ASSERT_EQ(in, 1) << ix << ", " << iy;
          }
        }
    }
  }
  Shard(0, 2).ownedBands({}, bands);
  EXPECT_TRUE(bands.empty());
}

}  // namespace
}  // namespace tessera
