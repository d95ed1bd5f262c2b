#include "gateway/TilePyramid.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <initializer_list>
#include <tuple>

namespace tessera {
namespace {

CellBounds B(int64_t min_x, int64_t min_y, int64_t max_x, int64_t max_y) { return {min_x, min_y, max_x, max_y}; }

void ExpectBounds(const CellBounds& got, const CellBounds& want) {
  EXPECT_EQ(got.min_x, want.min_x);
  EXPECT_EQ(got.min_y, want.min_y);
  EXPECT_EQ(got.max_x, want.max_x);
  EXPECT_EQ(got.max_y, want.max_y);
}

TEST(TilePyramid, FitsSmallestAlignedZoom) {
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 1, 1)).maxZoom(), 0);
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 256, 256)).maxZoom(), 0);
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 257, 10)).maxZoom(), 1);
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 10, 257)).maxZoom(), 1);  // height decides too
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 512, 512)).maxZoom(), 1);
  EXPECT_EQ(TilePyramid::FitAligned(B(-64, -128, 448, 0)).maxZoom(), 1);  // 512 wide, aligned
  EXPECT_EQ(TilePyramid::FitAligned(B(-64, -128, 449, 0)).maxZoom(), 2);  // 513 wide
  EXPECT_EQ(TilePyramid::FitAligned(B(1, 0, 257, 1)).maxZoom(), 0);       // any origin is aligned at Z = 0
  // 512 wide from x = 1: at Z = 1 the origin must be even (0), and [0, 512) misses
  // cell 512, so alignment costs one zoom here.
  EXPECT_EQ(TilePyramid::FitAligned(B(1, 0, 513, 1)).maxZoom(), 2);
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 256 * 1024, 1)).maxZoom(), 10);
  EXPECT_EQ(TilePyramid::FitAligned(B(0, 0, 256 * 1024 + 1, 1)).maxZoom(), 11);
}

TEST(TilePyramid, OriginIsAlignedAndCovers) {
  const TilePyramid p = TilePyramid::FitAligned(B(-1000, -1000, -10, -10));
  ASSERT_EQ(p.maxZoom(), 2);
  EXPECT_EQ(p.originX(), -1000);  // floor(-1000 / 4) * 4
  EXPECT_EQ(p.originTop(), -8);   // ceil(-10 / 4) * 4
  EXPECT_TRUE(p.aligned());
  const TilePyramid q = TilePyramid::FitAligned(B(-3, -5, 200, 7));
  EXPECT_EQ(q.maxZoom(), 0);
  EXPECT_EQ(q.originX(), -3);
  EXPECT_EQ(q.originTop(), 7);
  // Every fit covers its bounds, with an origin on a multiple of 2^Z.
  for (int64_t a = -700; a < 700; a += 37) {
    for (int64_t w = 1; w < 3000; w += 211) {
      const CellBounds b = B(a, a / 3, a + w, a / 3 + w / 2 + 1);
      const TilePyramid f = TilePyramid::FitAligned(b);
      EXPECT_TRUE(f.aligned());
      EXPECT_LE(f.originX(), b.min_x);
      EXPECT_GE(f.originX() + f.sideCells(), b.max_x);
      EXPECT_GE(f.originTop(), b.max_y);
      EXPECT_LE(f.originTop() - f.sideCells(), b.min_y);
      if (f.maxZoom() > 0) {  // and one zoom less would not
        const int z = f.maxZoom() - 1;
        const int64_t s = int64_t{1} << z;
        const int64_t ox = (b.min_x >= 0 ? b.min_x / s : -((-b.min_x + s - 1) / s)) * s;
        const int64_t top = (b.max_y >= 0 ? (b.max_y + s - 1) / s : -((-b.max_y) / s)) * s;
        EXPECT_TRUE(ox + (256 << z) < b.max_x || top - (256 << z) > b.min_y) << a << " " << w;
      }
    }
  }
}

TEST(TilePyramid, TileBlocksAreOneLevelRead) {
  const TilePyramid p = TilePyramid::FitAligned(B(0, 0, 1024, 1024));  // Z = 2, origin (0, 1024)
  ASSERT_EQ(p.maxZoom(), 2);
  auto t = p.tileBlocks(0, 0, 0);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->level, 2);
  ExpectBounds(t->blocks, B(0, 0, 256, 256));
  t = p.tileBlocks(2, 3, 0);  // north-east tile of the finest zoom: cells = blocks
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->level, 0);
  ExpectBounds(t->blocks, B(768, 768, 1024, 1024));
  t = p.tileBlocks(1, 1, 1);  // south-east quarter at level 1
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->level, 1);
  ExpectBounds(t->blocks, B(256, 0, 512, 256));
  // Negative, aligned origin.
  const TilePyramid n = TilePyramid::FitAligned(B(-1000, -1000, -10, -10));
  t = n.tileBlocks(0, 0, 0);
  ASSERT_TRUE(t.ok());
  ExpectBounds(t->blocks, B(-250, -258, 6, -2));  // cells [-1000, 24) x [-1032, -8) / 4
  EXPECT_EQ(n.tileBlocks(3, 0, 0).error().kind, ErrorKind::kOutOfRange);
  // An unaligned pyramid cannot be read level by level.
  const TilePyramid u = TilePyramid::Make(2, 1, 0);
  EXPECT_FALSE(u.aligned());
  ASSERT_FALSE(u.tileBlocks(0, 0, 0).ok());
  EXPECT_EQ(u.tileBlocks(0, 0, 0).error().kind, ErrorKind::kInvalidArgument);
}

TEST(TilePyramid, EmptyBoundsGiveZoomZero) {
  const TilePyramid p = TilePyramid::FitAligned(CellBounds{});
  EXPECT_EQ(p.maxZoom(), 0);
  auto t = p.tileCells(0, 0, 0);
  ASSERT_TRUE(t.ok());
  ExpectBounds(t->cells, B(0, -256, 256, 0));
  EXPECT_EQ(t->cells_per_px, 1);
  EXPECT_FALSE(p.tileCells(1, 0, 0).ok());
  // Inverted bounds count as empty too.
  EXPECT_EQ(TilePyramid::FitAligned(B(10, 10, 5, 5)).maxZoom(), 0);
}

TEST(TilePyramid, HugeBoundsAreCapped) {
  const TilePyramid p = TilePyramid::FitAligned(B(INT64_MIN / 2, 0, INT64_MAX / 2, 1));
  EXPECT_EQ(p.maxZoom(), TilePyramid::kMaxZoom);
  EXPECT_TRUE(p.aligned());
}

TEST(TilePyramid, FinestZoomOneCellPerPixelYDown) {
  // 512 x 512 cells: Z = 1, 2 x 2 tiles at the finest zoom.
  const TilePyramid p = TilePyramid::Make(1, -64, 384);
  ASSERT_EQ(p.maxZoom(), 1);
  auto t00 = p.tileCells(1, 0, 0);
  ASSERT_TRUE(t00.ok());
  EXPECT_EQ(t00->cells_per_px, 1);
  ExpectBounds(t00->cells, B(-64, 128, 192, 384));  // top-left tile: north-west quarter
  auto t11 = p.tileCells(1, 1, 1);
  ASSERT_TRUE(t11.ok());
  ExpectBounds(t11->cells, B(192, -128, 448, 128));  // bottom-right: south-east quarter
  auto t01 = p.tileCells(1, 0, 1);  // x = 0, y = 1: south-west
  ASSERT_TRUE(t01.ok());
  ExpectBounds(t01->cells, B(-64, -128, 192, 128));

  // Exact corners: pixel (0, 0) of tile 1/0/0 is the north-west cell (min_x, max_y - 1),
  // pixel (255, 255) of tile 1/1/1 the south-east cell (max_x - 1, min_y).
  ExpectBounds(t00->pixelCells(0, 0), B(-64, 383, -63, 384));
  ExpectBounds(t00->pixelCells(255, 0), B(191, 383, 192, 384));
  ExpectBounds(t00->pixelCells(0, 255), B(-64, 128, -63, 129));
  ExpectBounds(t11->pixelCells(255, 255), B(447, -128, 448, -127));
  ExpectBounds(t01->pixelCells(0, 0), B(-64, 127, -63, 128));  // just below t00's last row
}

TEST(TilePyramid, CoarseZoomPixelsCoverBlocks) {
  const TilePyramid p = TilePyramid::Make(2, 0, 1024);  // Z = 2
  ASSERT_EQ(p.maxZoom(), 2);
  auto t = p.tileCells(0, 0, 0);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->cells_per_px, 4);
  ExpectBounds(t->cells, B(0, 0, 1024, 1024));
  ExpectBounds(t->pixelCells(0, 0), B(0, 1020, 4, 1024));
  ExpectBounds(t->pixelCells(255, 255), B(1020, 0, 1024, 4));
  auto m = p.tileCells(1, 1, 0);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->cells_per_px, 2);
  ExpectBounds(m->cells, B(512, 512, 1024, 1024));
  ExpectBounds(m->pixelCells(0, 0), B(512, 1022, 514, 1024));
}

TEST(TilePyramid, OutOfRangeTiles) {
  const TilePyramid p = TilePyramid::Make(2, 0, 1024);  // Z = 2
  const std::initializer_list<std::tuple<int, int, int>> bad = {
      {-1, 0, 0}, {3, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {0, 0, -1},
      {2, 4, 0},  {2, 0, 4}, {1, 2, 1}, {2, INT32_MAX, 0}, {INT32_MAX, 0, 0}, {INT32_MIN, 0, 0}};
  for (auto [z, x, y] : bad) {
    auto t = p.tileCells(z, x, y);
    ASSERT_FALSE(t.ok()) << z << "/" << x << "/" << y;
    EXPECT_EQ(t.error().kind, ErrorKind::kOutOfRange);
  }
  EXPECT_TRUE(p.tileCells(2, 3, 3).ok());
}

TEST(TilePyramid, BoundsInMetres) {
  const TilePyramid p = TilePyramid::Make(1, -64, 384);  // side 512 cells
  const MetreRect m = p.boundsM(0.05);
  EXPECT_DOUBLE_EQ(m.min_x, -3.2);
  EXPECT_DOUBLE_EQ(m.max_x, -3.2 + 25.6);
  EXPECT_DOUBLE_EQ(m.max_y, 19.2);
  EXPECT_DOUBLE_EQ(m.min_y, 19.2 - 25.6);
}

}  // namespace
}  // namespace tessera
