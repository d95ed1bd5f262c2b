#pragma once
// Log-odds cells to the ROS 2 occupancy convention (nav_msgs/OccupancyGrid):
// int8 percent 0..100, -1 for a cell never observed. Pure: the DDS adapter copies
// the raster into the message.
#include <cstdint>
#include <vector>

#include "core/WorldGrid.h"

namespace tessera {

// round(100 * p) with p = 1 - 1/(1 + e^L); NaN (unknown) is -1. L = 0 (observed,
// no evidence either way) is 50.
int8_t OccupancyPercent(float log_odds);

// The window's cells, row-major, row 0 at window.min_y (the ROS map origin row).
std::vector<int8_t> RasterizeOccupancy(const WorldGrid& grid, const CellBounds& window);

// A rectangle of a raster in its own cell coordinates (x right, y up from row 0).
struct RasterRect {
  int64_t x = 0, y = 0, width = 0, height = 0;
  bool operator==(const RasterRect&) const = default;
};

// Re-rasterizes the cells of one chunk that lie in `window` into `raster` (the
// window's raster, as RasterizeOccupancy made it). Returns the chunk's rectangle
// in raster coordinates (width 0 when the chunk is outside the window) and sets
// *changed when any cell's value changed. A missing chunk rasterizes as unknown.
RasterRect UpdateRasterChunk(const WorldGrid& grid, const CellBounds& window, ChunkKey chunk,
                             std::vector<int8_t>& raster, bool* changed);

// The blocks (block_cells square, aligned to the raster's corner, clipped at its
// edges) in which `after` differs from `before`, in row-then-column order. Both
// rasters are width x height.
std::vector<RasterRect> ChangedBlocks(const std::vector<int8_t>& before, const std::vector<int8_t>& after,
                                      int64_t width, int64_t height, int64_t block_cells);

// The cells of `rect`, row-major, for an update message.
std::vector<int8_t> CropRaster(const std::vector<int8_t>& raster, int64_t width, const RasterRect& rect);

}  // namespace tessera
