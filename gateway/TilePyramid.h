#pragma once
// The XYZ tile pyramid over the world map (pure: no I/O).
//
// Geometry. Tiles are kTilePx x kTilePx pixels, numbered XYZ-style (x east, y DOWN,
// so north is at the top). At the finest zoom Z one pixel is one world cell; at zoom
// z one pixel covers s = 2^(Z-z) x 2^(Z-z) cells, and zoom 0 is one tile holding the
// whole map. The pyramid is a square of side kTilePx * 2^Z cells whose top-left
// corner is the origin (origin_x, origin_top): world cell column origin_x is the
// leftmost, world cell row origin_top - 1 the topmost (origin_top is exclusive,
// like CellBounds::max_y).
//
// Exactly: with s = 2^(Z-z), tile (z, x, y) pixel (px, py) covers the world cells
//   ix in [origin_x + (x*256 + px)*s,      origin_x + (x*256 + px + 1)*s)
//   iy in [origin_top - (y*256 + py + 1)*s, origin_top - (y*256 + py)*s)
// so pixel row py = 0 of tile y = 0 holds the northmost cells, and column px = 0 of
// tile x = 0 the westmost. TileRect::pixelCells computes this.
//
// Alignment. FitAligned puts the origin on a multiple of 2^Z cells, so every pixel
// of every zoom is one block of the world-aligned level l = Z - z (MapSource.h):
// tile (z, x, y) is exactly the 256 x 256 blocks tileBlocks(z, x, y) of level Z - z,
// read with one MapSource::readLevel call; those are the wavelet tree's own scaling
// coefficients (docs/models.md §4).
//
// The pyramid follows the map: FitAligned(source.bounds()) is recomputed as the map
// grows, so the origin and Z can change between requests (clients re-read
// /api/status, or get a "pyramid" WebSocket message).
#include <cstdint>

#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

// Which world cells one tile covers (half-open, in world cell indices). It may
// reach beyond the mapped area: cells there are unknown.
struct TileRect {
  CellBounds cells;
  int64_t cells_per_px = 1;  // s = 2^(Z-z): a pixel covers s x s cells

  // The s x s world cells under pixel (px, py), px, py in [0, kTilePx).
  CellBounds pixelCells(int px, int py) const {
    return {cells.min_x + px * cells_per_px, cells.max_y - (py + 1) * cells_per_px,
            cells.min_x + (px + 1) * cells_per_px, cells.max_y - py * cells_per_px};
  }
};

// A rectangle in world metres (x east, y north).
struct MetreRect {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
};

class TilePyramid {
 public:
  static constexpr int kTilePx = 256;
  // Chunk keys are int32, so a grid spans at most 2^32 * 64 = 2^38 cells = 256 * 2^30.
  static constexpr int kMaxZoom = 30;

  // The smallest Z such that the square of kTilePx * 2^Z cells whose origin
  // (origin_x, origin_top) is floor(min_x / 2^Z) * 2^Z, ceil(max_y / 2^Z) * 2^Z covers
  // the bounds (those are the aligned origins that reach furthest east and south, so
  // no other aligned square fits at a smaller Z). Empty bounds give Z = 0 with the
  // origin at (0, 0): tile 0/0/0 covers [0, 256) x [-256, 0), all unknown. Bounds no
  // pyramid up to kMaxZoom covers give kMaxZoom (the map's far parts are then
  // outside every tile).
  static TilePyramid FitAligned(const CellBounds& bounds);
  // A pyramid with the given geometry (tests, tools); Z is clamped to [0, kMaxZoom].
  static TilePyramid Make(int max_zoom, int64_t origin_x, int64_t origin_top);

  bool operator==(const TilePyramid&) const = default;

  int maxZoom() const { return max_zoom_; }
  int64_t originX() const { return origin_x_; }
  int64_t originTop() const { return origin_top_; }
  // Side of the whole pyramid in cells: kTilePx * 2^Z.
  int64_t sideCells() const { return int64_t{kTilePx} << max_zoom_; }
  // Tiles per side at zoom z (2^z); z must be in [0, Z].
  static int64_t TilesPerSide(int z) { return int64_t{1} << z; }
  int64_t cellsPerPixel(int z) const { return int64_t{1} << (max_zoom_ - z); }

  // The cells of tile (z, x, y); kOutOfRange for z outside [0, Z] or x, y outside
  // [0, 2^z).
  Expected<TileRect> tileCells(int z, int x, int y) const;

  // Tile (z, x, y) as blocks of level Z - z (block indices in MapSource's sense,
  // half-open; blocks.max_y is the northern edge). Exact only for an aligned
  // pyramid (FitAligned): kInvalidArgument when the origin is not a multiple of
  // 2^Z; kOutOfRange as tileCells.
  struct Blocks {
    int level = 0;
    CellBounds blocks;
  };
  Expected<Blocks> tileBlocks(int z, int x, int y) const;
  bool aligned() const;

  // The whole pyramid square in metres (what zoom 0 shows), for viewers.
  MetreRect boundsM(double cell_m) const;

 private:
  TilePyramid(int max_zoom, int64_t origin_x, int64_t origin_top)
      : max_zoom_(max_zoom), origin_x_(origin_x), origin_top_(origin_top) {}
  int max_zoom_ = 0;
  int64_t origin_x_ = 0;
  int64_t origin_top_ = 0;
};

}  // namespace tessera
