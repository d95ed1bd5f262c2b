#pragma once
// Tile rendering: a WorldGrid tile as an 8-bit palette PNG (pure + libpng).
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
// Coarse zooms: a pixel covering s x s cells shows the MAXIMUM log-odds over the
// known cells of its block (unknown when none is known). The maximum keeps thin
// obstacles (a one-cell wall) visible when zoomed out; an average would wash them
// into the free space beside them, and a map that hides walls misleads more than
// one that shows free space a little darker.
#include <array>
#include <cstdint>
#include <vector>

#include "core/Expected.h"
#include "core/WorldGrid.h"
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
  int zlib_level = 1;  // 0..9; 1 is ~1 ms per tile and near the best size for maps
  Status validate() const;
};

// 256 x 256 palette indices, row-major, row 0 = north (the pure part of a tile).
// kOutOfRange when (z, x, y) is outside the pyramid.
Expected<std::vector<uint8_t>> RenderTileIndices(const WorldGrid& grid, const TilePyramid& pyramid, int z, int x,
                                                 int y);

// Encodes kTilePx^2 palette indices as a PNG (PNG_COLOR_TYPE_PALETTE, bit depth 8,
// the palette above). kInvalidArgument for a wrong size or bad options, kIo if
// libpng fails.
Expected<std::vector<uint8_t>> EncodeTilePng(const std::vector<uint8_t>& indices, const TileRenderOptions& options = {});

// RenderTileIndices then EncodeTilePng.
Expected<std::vector<uint8_t>> RenderTilePng(const WorldGrid& grid, const TilePyramid& pyramid, int z, int x, int y,
                                             const TileRenderOptions& options = {});

}  // namespace tessera
