#include "gateway/TilePyramid.h"

#include <string>

namespace tessera {

TilePyramid TilePyramid::FitTo(const CellBounds& bounds) {
  // Unsigned differences: exact for any max > min, even at the int64 extremes.
  const uint64_t width = bounds.max_x > bounds.min_x
                             ? static_cast<uint64_t>(bounds.max_x) - static_cast<uint64_t>(bounds.min_x)
                             : 0;
  const uint64_t height = bounds.max_y > bounds.min_y
                              ? static_cast<uint64_t>(bounds.max_y) - static_cast<uint64_t>(bounds.min_y)
                              : 0;
  const uint64_t extent = width > height ? width : height;
  int z = 0;
  while (z < kMaxZoom && (uint64_t{kTilePx} << z) < extent) ++z;
  return TilePyramid(z, bounds.min_x, bounds.max_y);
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
