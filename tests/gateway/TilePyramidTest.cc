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

TEST(TilePyramid, FitsSmallestZoom) {
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 1, 1)).maxZoom(), 0);
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 256, 256)).maxZoom(), 0);
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 257, 10)).maxZoom(), 1);
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 10, 257)).maxZoom(), 1);  // height decides too
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 512, 512)).maxZoom(), 1);
  EXPECT_EQ(TilePyramid::FitTo(B(-64, -128, 448, 0)).maxZoom(), 1);  // 512 wide
  EXPECT_EQ(TilePyramid::FitTo(B(-64, -128, 449, 0)).maxZoom(), 2);  // 513 wide
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 256 * 1024, 1)).maxZoom(), 10);
  EXPECT_EQ(TilePyramid::FitTo(B(0, 0, 256 * 1024 + 1, 1)).maxZoom(), 11);
}

TEST(TilePyramid, OriginIsTopLeft) {
  const TilePyramid p = TilePyramid::FitTo(B(-64, -128, 448, 64));
  EXPECT_EQ(p.originX(), -64);
  EXPECT_EQ(p.originTop(), 64);
  EXPECT_EQ(p.sideCells(), 512);
}

TEST(TilePyramid, EmptyBoundsGiveZoomZero) {
  const TilePyramid p = TilePyramid::FitTo(CellBounds{});
  EXPECT_EQ(p.maxZoom(), 0);
  auto t = p.tileCells(0, 0, 0);
  ASSERT_TRUE(t.ok());
  ExpectBounds(t->cells, B(0, -256, 256, 0));
  EXPECT_EQ(t->cells_per_px, 1);
  EXPECT_FALSE(p.tileCells(1, 0, 0).ok());
  // Inverted bounds count as empty too.
  EXPECT_EQ(TilePyramid::FitTo(B(10, 10, 5, 5)).maxZoom(), 0);
}

TEST(TilePyramid, HugeBoundsAreCapped) {
  const TilePyramid p = TilePyramid::FitTo(B(INT64_MIN / 2, 0, INT64_MAX / 2, 1));
  EXPECT_EQ(p.maxZoom(), TilePyramid::kMaxZoom);
}

TEST(TilePyramid, FinestZoomOneCellPerPixelYDown) {
  // 512 x 512 cells: Z = 1, 2 x 2 tiles at the finest zoom.
  const TilePyramid p = TilePyramid::FitTo(B(-64, -128, 448, 384));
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
  const TilePyramid p = TilePyramid::FitTo(B(0, 0, 1024, 1024));  // Z = 2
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
  const TilePyramid p = TilePyramid::FitTo(B(0, 0, 1024, 1024));  // Z = 2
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
  const TilePyramid p = TilePyramid::FitTo(B(-64, -128, 448, 384));  // side 512 cells
  const MetreRect m = p.boundsM(0.05);
  EXPECT_DOUBLE_EQ(m.min_x, -3.2);
  EXPECT_DOUBLE_EQ(m.max_x, -3.2 + 25.6);
  EXPECT_DOUBLE_EQ(m.max_y, 19.2);
  EXPECT_DOUBLE_EQ(m.min_y, 19.2 - 25.6);
}

}  // namespace
}  // namespace tessera
