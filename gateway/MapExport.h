#pragma once
// The whole map as one image (pure + libpng): ROS map_server's map.yaml + map.pgm,
// and a PNG in the tile palette.
//
// Raster. Level K (MapSource.h) of the map's bounds: blocks of 2^K x 2^K cells,
// from floor(min / 2^K) to ceil(max / 2^K), so the image covers every observed cell;
// pixel row 0 is the NORTHmost block row (image convention), column 0 the westmost.
// An empty map exports as one unknown pixel at the origin.
//
// map_server (trinary, negate 0): a block of probability p = 1 - 1/(1 + e^L) is
//   occupied, pixel 0,    when p > occupied_thresh = 0.65
//   free,     pixel 254,  when p < free_thresh = 0.196
//   unknown,  pixel 205,  otherwise and when never observed (NaN)
// map_server reads a pixel back as occ = (255 - pixel) / 255 and applies the same
// thresholds, so 0 -> 1.0 (occupied), 254 -> 0.0039 (free), 205 -> 0.1961 (just
// above free_thresh: unknown). origin is the lower-left corner of the image in
// metres, [x, y, 0]; resolution is cell_m * 2^K.
#include <cstdint>
#include <string>
#include <vector>

#include "core/Expected.h"
#include "gateway/MapSource.h"
#include "gateway/TileRenderer.h"

namespace tessera {

inline constexpr double kMapOccupiedThresh = 0.65;
inline constexpr double kMapFreeThresh = 0.196;
inline constexpr uint8_t kPgmOccupied = 0, kPgmFree = 254, kPgmUnknown = 205;

struct MapExportOptions {
  int level = 0;                            // K in [0, 40]
  BlockReduction reduction = BlockReduction::kMax;  // how a block of level K > 0 becomes a pixel
  uint64_t max_cells = uint64_t{64} << 20;  // width * height above this: kOutOfRange
  Status validate() const;
};

// The exported raster's geometry (what map.yaml says).
struct MapRaster {
  int level = 0;
  BlockReduction reduction = BlockReduction::kMax;
  CellBounds blocks;  // in level-K block indices
  int64_t width = 0, height = 0;
  double resolution_m = 0;
  double origin_x_m = 0, origin_y_m = 0;  // lower-left corner
  uint64_t version = 0;                   // source.version() before the read
};

// Geometry only: kOutOfRange (with the size and the limit) when too large.
Expected<MapRaster> PlanMapExport(const MapSource& source, const MapExportOptions& options);

// The pgm pixel of one log-odds value (NaN: unknown).
uint8_t PgmPixelOf(float log_odds);

// "image: <image>\nresolution: ...\norigin: [x, y, 0.0]\nnegate: 0\n..." for map_server.
std::string MapYaml(const MapRaster& raster, const std::string& image);
// Binary PGM (P5, maxval 255), rows north first; a comment line names the origin,
// resolution and version so a pgm can be matched to its yaml.
Expected<std::string> MapPgm(const MapSource& source, const MapRaster& raster);
// PNG in the tile palette (TileRenderer.h), same rows as the pgm.
Expected<std::vector<uint8_t>> MapPng(const MapSource& source, const MapRaster& raster,
                                      const TileRenderOptions& options = {});

}  // namespace tessera
