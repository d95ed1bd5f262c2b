#include "gateway/TilePyramid.h"

#include <algorithm>
#include <string>

#include "core/IntegerDivision.h"

namespace tessera {

TilePyramid TilePyramid::FitAligned(const CellBounds& bounds) {
  if (bounds.empty()) return TilePyramid(0, 0, 0);
  // Bounds far beyond what the int32 chunk keys allow are clamped first so the
  // arithmetic below cannot overflow (2^40 cells > 256 * 2^kMaxZoom).
  constexpr int64_t kLim = int64_t{1} << 40;
  const int64_t min_x = std::clamp(bounds.min_x, -kLim, kLim), max_x = std::clamp(bounds.max_x, -kLim, kLim);
  const int64_t min_y = std::clamp(bounds.min_y, -kLim, kLim), max_y = std::clamp(bounds.max_y, -kLim, kLim);
  for (int z = 0;; ++z) {
    const int64_t a = int64_t{1} << z;
    const int64_t ox = FloorDiv(min_x, a) * a, top = CeilDiv(max_y, a) * a;
    const int64_t side = int64_t{kTilePx} << z;
    if ((ox + side >= max_x && top - side <= min_y) || z == kMaxZoom) return TilePyramid(z, ox, top);
  }
}

TilePyramid TilePyramid::Make(int max_zoom, int64_t origin_x, int64_t origin_top) {
  return TilePyramid(std::clamp(max_zoom, 0, kMaxZoom), origin_x, origin_top);
}

bool TilePyramid::aligned() const {
  const int64_t mask = (int64_t{1} << max_zoom_) - 1;
  return (origin_x_ & mask) == 0 && (origin_top_ & mask) == 0;  // two's complement: exact for negatives
}

Expected<TilePyramid::Blocks> TilePyramid::tileBlocks(int z, int x, int y) const {
  if (!aligned()) {
    return MakeError(ErrorKind::kInvalidArgument, "pyramid origin (" + std::to_string(origin_x_) + ", " +
                                                      std::to_string(origin_top_) + ") is not a multiple of 2^" +
                                                      std::to_string(max_zoom_));
  }
  auto rect = tileCells(z, x, y);
  if (!rect) return rect.error();
  Blocks b;
  b.level = max_zoom_ - z;
  const int64_t s = rect->cells_per_px;  // 2^level; the rect's corners are multiples of it
  b.blocks = {rect->cells.min_x / s, rect->cells.min_y / s, rect->cells.max_x / s, rect->cells.max_y / s};
  return b;
}

Expected<TileRect> TilePyramid::tileCells(int z, int x, int y) const {
  if (z < 0 || z > max_zoom_) {
    return MakeError(ErrorKind::kOutOfRange,
                     "zoom " + std::to_string(z) + " outside [0, " + std::to_string(max_zoom_) + "]");
  }
  const int64_t n = TilesPerSide(z);
  if (x < 0 || x >= n || y < 0 || y >= n) {
    return MakeError(ErrorKind::kOutOfRange, "tile " + std::to_string(z) + "/" + std::to_string(x) + "/" +
                                                 std::to_string(y) + " outside [0, " + std::to_string(n) +
                                                 ") at zoom " + std::to_string(z));
  }
  const int64_t s = cellsPerPixel(z);
  const int64_t span = int64_t{kTilePx} * s;
  TileRect r;
  r.cells_per_px = s;
  r.cells.min_x = origin_x_ + x * span;
  r.cells.max_x = r.cells.min_x + span;
  r.cells.max_y = origin_top_ - y * span;  // y counts down from the top (north)
  r.cells.min_y = r.cells.max_y - span;
  return r;
}

MetreRect TilePyramid::boundsM(double cell_m) const {
  const double side = static_cast<double>(sideCells()) * cell_m;
  const double left = static_cast<double>(origin_x_) * cell_m;
  const double top = static_cast<double>(origin_top_) * cell_m;
  return {left, top - side, left + side, top};
}

}  // namespace tessera
