#include "fusion/OccupancyRaster.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "core/Check.h"
#include "core/LogOdds.h"

namespace tessera {

namespace {
// round(100 p) >= k + 1 exactly when L >= logit((k + 0.5) / 100): 100 thresholds
// replace an exp per cell (a 1200 x 600 window is rasterized several times a second).
struct PercentThresholds {
  std::array<double, 100> t;
  PercentThresholds() {
    for (int k = 0; k < 100; ++k) t[static_cast<size_t>(k)] = LogOddsFromProbability((k + 0.5) / 100.0);
  }
};
}  // namespace

int8_t OccupancyPercent(float log_odds) {
  if (std::isnan(log_odds)) return -1;
  static const PercentThresholds kThresholds;
  const auto& t = kThresholds.t;
  return static_cast<int8_t>(std::upper_bound(t.begin(), t.end(), static_cast<double>(log_odds)) - t.begin());
}

std::vector<int8_t> RasterizeOccupancy(const WorldGrid& grid, const CellBounds& window) {
  const int64_t w = window.max_x - window.min_x, h = window.max_y - window.min_y;
  std::vector<int8_t> out(static_cast<size_t>(std::max<int64_t>(0, w) * std::max<int64_t>(0, h)), int8_t{-1});
  if (window.empty()) return out;
  constexpr int64_t n = WorldGrid::kChunkCells;
  // Chunk by chunk: one hash lookup per chunk, not per cell.
  const ChunkKey lo = WorldGrid::ChunkOf(window.min_x, window.min_y);
  const ChunkKey hi = WorldGrid::ChunkOf(window.max_x - 1, window.max_y - 1);
  for (int64_t cy = lo.cy; cy <= hi.cy; ++cy) {
    for (int64_t cx = lo.cx; cx <= hi.cx; ++cx) {
      const WorldGrid::Chunk* c = grid.findChunk({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
      if (c == nullptr) continue;
      const int64_t x0 = std::max(window.min_x, cx * n), x1 = std::min(window.max_x, (cx + 1) * n);
      const int64_t y0 = std::max(window.min_y, cy * n), y1 = std::min(window.max_y, (cy + 1) * n);
      for (int64_t iy = y0; iy < y1; ++iy) {
        const float* row = c->data() + (iy - cy * n) * n;
        int8_t* dst = out.data() + (iy - window.min_y) * w;
        for (int64_t ix = x0; ix < x1; ++ix) dst[ix - window.min_x] = OccupancyPercent(row[ix - cx * n]);
      }
    }
  }
  return out;
}

RasterRect UpdateRasterChunk(const WorldGrid& grid, const CellBounds& window, ChunkKey chunk,
                             std::vector<int8_t>& raster, bool* changed) {
  constexpr int64_t n = WorldGrid::kChunkCells;
  const int64_t w = window.max_x - window.min_x;
  TESSERA_CHECK(raster.size() == static_cast<size_t>(w * (window.max_y - window.min_y)));
  *changed = false;
  const int64_t x0 = std::max(window.min_x, int64_t{chunk.cx} * n), x1 = std::min(window.max_x, (int64_t{chunk.cx} + 1) * n);
  const int64_t y0 = std::max(window.min_y, int64_t{chunk.cy} * n), y1 = std::min(window.max_y, (int64_t{chunk.cy} + 1) * n);
  if (x0 >= x1 || y0 >= y1) return {};
  const WorldGrid::Chunk* c = grid.findChunk(chunk);
  for (int64_t iy = y0; iy < y1; ++iy) {
    int8_t* dst = raster.data() + (iy - window.min_y) * w;
    for (int64_t ix = x0; ix < x1; ++ix) {
      const int8_t v = c == nullptr ? int8_t{-1}
                                    : OccupancyPercent((*c)[static_cast<size_t>((iy - int64_t{chunk.cy} * n) * n +
                                                                                (ix - int64_t{chunk.cx} * n))]);
      int8_t& d = dst[ix - window.min_x];
      if (d != v) *changed = true;
      d = v;
    }
  }
  return {x0 - window.min_x, y0 - window.min_y, x1 - x0, y1 - y0};
}

std::vector<RasterRect> ChangedBlocks(const std::vector<int8_t>& before, const std::vector<int8_t>& after,
                                      int64_t width, int64_t height, int64_t block_cells) {
  TESSERA_CHECK(width >= 0 && height >= 0 && block_cells > 0);
  TESSERA_CHECK(before.size() == static_cast<size_t>(width * height) && after.size() == before.size());
  std::vector<RasterRect> out;
  for (int64_t by = 0; by < height; by += block_cells) {
    for (int64_t bx = 0; bx < width; bx += block_cells) {
      const RasterRect r{bx, by, std::min(block_cells, width - bx), std::min(block_cells, height - by)};
      bool changed = false;
      for (int64_t y = r.y; y < r.y + r.height && !changed; ++y) {
        const size_t off = static_cast<size_t>(y * width + r.x);
        changed = std::memcmp(before.data() + off, after.data() + off, static_cast<size_t>(r.width)) != 0;
      }
      if (changed) out.push_back(r);
    }
  }
  return out;
}

std::vector<int8_t> CropRaster(const std::vector<int8_t>& raster, int64_t width, const RasterRect& rect) {
  std::vector<int8_t> out(static_cast<size_t>(rect.width * rect.height));
  for (int64_t y = 0; y < rect.height; ++y)
    std::memcpy(out.data() + y * rect.width, raster.data() + (rect.y + y) * width + rect.x, static_cast<size_t>(rect.width));
  return out;
}

}  // namespace tessera
