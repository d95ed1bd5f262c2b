#pragma once
// Tile rendering: a MapSource tile as an 8-bit palette PNG (pure + libpng).
//
// Colour map (also in docs/tiles.md). Each pixel is one palette index:
//   known cell, log-odds L:  p = 1 - 1/(1 + e^L)            (core/LogOdds.h)
//                            index = round(p * 249)          in [0, 249]
//                            RGB   = grey g = 255 - round(index * 255 / 249)
//                            so index 0 = white (free, p = 0), index 249 = black
//                            (occupied, p = 1), p = 0.5 -> index 125 = grey 127.
//   unknown (NaN, never observed): index 250 = RGB (196, 214, 236), a light blue
//                            that no grey level equals, so "never observed" stays
//                            distinct from both free and "observed, p = 0.5".
// The palette has kPaletteSize = 251 entries; no transparency.
//
// Coarse zooms: a pixel covering s x s cells shows its block's value at level
// log2(s) as the MapSource gives it, reduced by the caller's BlockReduction: walls
// first (kMax: an occupied cell makes its block occupied, docs/tiles.md) or the MEAN
// log-odds over the block's observed cells, the wavelet map's own scaling coefficient
// (docs/models.md §4). Unknown when none is observed. A tile of any zoom is one
// readLevel call.
#include <array>
#include <cstdint>
#include <vector>

#include "core/Expected.h"
#include "core/WorldGrid.h"
#include "gateway/MapSource.h"
#include "gateway/TilePyramid.h"

namespace tessera {

inline constexpr int kGreyLevels = 250;                // palette indices 0..249
inline constexpr uint8_t kUnknownIndex = kGreyLevels;  // 250
inline constexpr int kPaletteSize = kGreyLevels + 1;

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};
inline constexpr Rgb kUnknownRgb{196, 214, 236};

// The colour map above.
const std::array<Rgb, kPaletteSize>& TilePalette();
// Palette index of one log-odds value (NaN -> kUnknownIndex).
uint8_t PaletteIndexOf(float log_odds);

struct TileRenderOptions {
  int zlib_level = 1;  // 0..9; 1 is near the best size for maps at little CPU (docs/gateway.md)
  Status validate() const;
};

// 256 x 256 palette indices, row-major, row 0 = north (the pure part of a tile):
// one source.readLevel of the tile's blocks (TilePyramid::tileBlocks), rows flipped.
// kOutOfRange when (z, x, y) is outside the pyramid, kInvalidArgument for a pyramid
// that is not aligned; the source's error otherwise.
Expected<std::vector<uint8_t>> RenderTileIndices(const MapSource& source, const TilePyramid& pyramid, int z, int x,
                                                 int y, BlockReduction reduction);

// Encodes width x height palette indices (row 0 first) as a PNG
// (PNG_COLOR_TYPE_PALETTE, bit depth 8, the palette above). kInvalidArgument for a
// wrong size, an index outside the palette or bad options, kIo if libpng fails.
Expected<std::vector<uint8_t>> EncodePalettePng(const std::vector<uint8_t>& indices, int width, int height,
                                                const TileRenderOptions& options = {});
// EncodePalettePng of one kTilePx x kTilePx tile.
Expected<std::vector<uint8_t>> EncodeTilePng(const std::vector<uint8_t>& indices, const TileRenderOptions& options = {});

// RenderTileIndices then EncodeTilePng.
Expected<std::vector<uint8_t>> RenderTilePng(const MapSource& source, const TilePyramid& pyramid, int z, int x, int y,
                                             BlockReduction reduction, const TileRenderOptions& options = {});

}  // namespace tessera
