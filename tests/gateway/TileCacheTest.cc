#include "gateway/TileCache.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace tessera {
namespace {

std::shared_ptr<const CachedTile> Tile(size_t bytes, const std::string& tag = "\"t\"") {
  auto t = std::make_shared<CachedTile>();
  t->png.assign(bytes, 'x');
  t->etag = tag;
  return t;
}

TileKey Key(const TilePyramid& p, int z, int x, int y) { return {p.maxZoom(), p.originX(), p.originTop(), z, x, y}; }

TEST(TileCache, HitsMissesAndLruByBytes) {
  TileCacheOptions o;
  o.max_bytes = 300;
  TileCache c(o);
  const TilePyramid p = TilePyramid::Make(2, 0, 1024);
  EXPECT_EQ(c.find(Key(p, 0, 0, 0)), nullptr);
  c.insert(Key(p, 0, 0, 0), Tile(100, "\"a\""), 0);
  c.insert(Key(p, 1, 0, 0), Tile(100), 0);
  c.insert(Key(p, 1, 1, 0), Tile(100), 0);
  ASSERT_NE(c.find(Key(p, 0, 0, 0)), nullptr);  // now the most recent
  EXPECT_EQ(c.find(Key(p, 0, 0, 0))->etag, "\"a\"");
  c.insert(Key(p, 1, 0, 1), Tile(100), 0);  // 400 > 300: the least recent (1/0/0) goes
  EXPECT_EQ(c.find(Key(p, 1, 0, 0)), nullptr);
  EXPECT_NE(c.find(Key(p, 1, 1, 0)), nullptr);
  EXPECT_NE(c.find(Key(p, 0, 0, 0)), nullptr);
  const TileCacheStats s = c.stats();
  EXPECT_EQ(s.bytes, 300u);
  EXPECT_EQ(s.entries, 3u);
  EXPECT_EQ(s.evictions, 1u);
  EXPECT_EQ(s.misses, 2u);
  EXPECT_EQ(s.hits, 4u);
  c.insert(Key(p, 2, 0, 0), Tile(301), 0);  // larger than the cache: not kept
  EXPECT_EQ(c.find(Key(p, 2, 0, 0)), nullptr);
  EXPECT_EQ(c.stats().bytes, 300u);
}

TEST(TileCache, InvalidateDropsTilesMeetingRegionsAtEveryZoom) {
  TileCache c;
  const TilePyramid p = TilePyramid::Make(1, 0, 512);  // 512 x 512 cells, origin (0, 512)
  for (auto [z, x, y] : {std::tuple{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 0, 1}, {1, 1, 1}})
    c.insert(Key(p, z, x, y), Tile(10), 0);
  // Cell (300, 100): east half, south half -> tile 1/1/1 and 0/0/0.
  c.invalidate(p, {{300, 100, 301, 101}}, 5);
  EXPECT_EQ(c.find(Key(p, 0, 0, 0)), nullptr);
  EXPECT_EQ(c.find(Key(p, 1, 1, 1)), nullptr);
  EXPECT_NE(c.find(Key(p, 1, 0, 0)), nullptr);
  EXPECT_NE(c.find(Key(p, 1, 1, 0)), nullptr);
  EXPECT_NE(c.find(Key(p, 1, 0, 1)), nullptr);
  // A region touching a tile's edge only (half-open) leaves it.
  c.invalidate(p, {{256, 512, 300, 600}}, 6);  // north of the pyramid
  EXPECT_NE(c.find(Key(p, 1, 1, 0)), nullptr);
  // Tiles of another pyramid go on any invalidation.
  const TilePyramid q = TilePyramid::Make(2, 0, 1024);
  c.insert(Key(q, 0, 0, 0), Tile(10), 6);
  c.invalidate(p, {}, 7);
  EXPECT_EQ(c.find(Key(q, 0, 0, 0)), nullptr);
  EXPECT_NE(c.find(Key(p, 1, 0, 0)), nullptr);
  c.clear(8);
  EXPECT_EQ(c.find(Key(p, 1, 0, 0)), nullptr);
  EXPECT_EQ(c.stats().entries, 0u);
  EXPECT_EQ(c.stats().bytes, 0u);
}

TEST(TileCache, RefusesTilesRenderedBeforeTheLastInvalidation) {
  TileCache c;
  const TilePyramid p = TilePyramid::Make(0, 0, 256);
  c.invalidate(p, {{0, 0, 1, 1}}, 10);
  c.insert(Key(p, 0, 0, 0), Tile(10), 9);  // rendered from version 9: may miss change 10
  EXPECT_EQ(c.find(Key(p, 0, 0, 0)), nullptr);
  EXPECT_EQ(c.stats().refused, 1u);
  c.insert(Key(p, 0, 0, 0), Tile(10), 10);
  EXPECT_NE(c.find(Key(p, 0, 0, 0)), nullptr);
}

TEST(TileCache, ZeroBytesDisables) {
  TileCacheOptions o;
  o.max_bytes = 0;
  TileCache c(o);
  const TilePyramid p = TilePyramid::Make(0, 0, 256);
  c.insert(Key(p, 0, 0, 0), Tile(1), 0);
  EXPECT_EQ(c.find(Key(p, 0, 0, 0)), nullptr);
}

}  // namespace
}  // namespace tessera
