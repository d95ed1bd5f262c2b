#include "gateway/TileRenderer.h"

#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <set>

#include "core/LogOdds.h"
#include "gateway/WorldGridMapSource.h"

namespace tessera {
namespace {

constexpr int kN = TilePyramid::kTilePx;
constexpr float kClamp = 100.0f;
constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0};

struct Decoded {
  uint32_t width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  std::vector<uint8_t> rgb;  // width * height * 3
  Rgb at(int px, int py) const {
    const size_t i = (static_cast<size_t>(py) * width + static_cast<size_t>(px)) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

// Decodes with libpng directly (tests only): IHDR fields, then RGB via the
// simplified API so the palette is applied by libpng, not by this test.
Decoded DecodePng(const std::vector<uint8_t>& png) {
  Decoded d;
  EXPECT_GE(png.size(), 33u);
  EXPECT_EQ(png_sig_cmp(png.data(), 0, 8), 0) << "not a PNG";
  EXPECT_EQ(std::memcmp(png.data() + 12, "IHDR", 4), 0);
  d.bit_depth = png[24];
  d.color_type = png[25];
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, png.data(), png.size())) {
    ADD_FAILURE() << "libpng: " << image.message;
    return d;
  }
  image.format = PNG_FORMAT_RGB;
  d.width = image.width;
  d.height = image.height;
  d.rgb.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, d.rgb.data(), 0, nullptr)) ADD_FAILURE() << "libpng: " << image.message;
  return d;
}

Decoded RenderAndDecode(const MapSource& g, const TilePyramid& p, int z, int x, int y) {
  auto png = RenderTilePng(g, p, z, x, y, BlockReduction::kMean);
  EXPECT_TRUE(png.ok()) << (png.ok() ? "" : png.error().ToString());
  if (!png.ok()) return {};
  return DecodePng(*png);
}

void Set(WorldGridMapSource& g, int64_t ix, int64_t iy, float l) {
  g.add(ix, iy, l == 0.0f ? 1.0f : l, kClamp);
  if (l == 0.0f) g.add(ix, iy, -1.0f, kClamp);  // known, log-odds exactly 0
}

Rgb Grey(int index) { return TilePalette()[static_cast<size_t>(index)]; }

TEST(TilePalette, ColourMap) {
  const auto& p = TilePalette();
  ASSERT_EQ(p.size(), 251u);
  EXPECT_EQ(p[0], kWhite);
  EXPECT_EQ(p[249], kBlack);
  EXPECT_EQ(p[kUnknownIndex], (Rgb{196, 214, 236}));
  std::set<int> greys;
  for (int i = 0; i < kGreyLevels; ++i) {
    EXPECT_EQ(p[i].r, p[i].g);
    EXPECT_EQ(p[i].r, p[i].b);
    if (i > 0) {
      EXPECT_LT(p[i].r, p[i - 1].r) << "darker as p grows";
    }
    greys.insert(p[i].r);
  }
  EXPECT_EQ(greys.size(), 250u);
  EXPECT_EQ(p[125].r, 127);  // p = 0.5
}

TEST(TilePalette, IndexOfLogOdds) {
  EXPECT_EQ(PaletteIndexOf(std::numeric_limits<float>::quiet_NaN()), kUnknownIndex);
  EXPECT_EQ(PaletteIndexOf(0.0f), 125);
  EXPECT_EQ(PaletteIndexOf(-30.0f), 0);
  EXPECT_EQ(PaletteIndexOf(30.0f), 249);
  EXPECT_EQ(PaletteIndexOf(-std::numeric_limits<float>::infinity()), 0);
  EXPECT_EQ(PaletteIndexOf(std::numeric_limits<float>::infinity()), 249);
  EXPECT_EQ(PaletteIndexOf(1.0f), std::lround(ProbabilityFromLogOdds(1.0) * 249));  // 182
  EXPECT_EQ(PaletteIndexOf(1.0f), 182);
  for (float l = -10; l < 10; l += 0.25f) EXPECT_LE(PaletteIndexOf(l), PaletteIndexOf(l + 0.25f));
}

TEST(TileRenderer, FinestZoomExactColours) {
  WorldGridMapSource g(0.1);
  Set(g, 0, 0, -20.0f);  // with (63, 63): bounds [0, 64)^2
  Set(g, 1, 2, -20.0f);  // free
  Set(g, 3, 4, 20.0f);   // occupied
  Set(g, 5, 6, 0.0f);    // observed, p = 0.5
  Set(g, 63, 63, 1.0f);  // north-east corner
  // Z = 0, origin (0, 64): pixel (px, py) = cell (px, 63 - py).
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  ASSERT_EQ(p.maxZoom(), 0);
  ASSERT_EQ(p.originTop(), 64);
  const Decoded d = RenderAndDecode(g, p, 0, 0, 0);
  ASSERT_EQ(d.width, 256u);
  ASSERT_EQ(d.height, 256u);
  EXPECT_EQ(d.bit_depth, 8);
  EXPECT_EQ(d.color_type, PNG_COLOR_TYPE_PALETTE);
  EXPECT_EQ(d.at(0, 63), kWhite);
  EXPECT_EQ(d.at(1, 63 - 2), kWhite);
  EXPECT_EQ(d.at(3, 63 - 4), kBlack);
  EXPECT_EQ(d.at(5, 63 - 6), (Rgb{127, 127, 127}));
  EXPECT_EQ(d.at(63, 0), Grey(182));
  EXPECT_EQ(d.at(0, 0), kUnknownRgb);      // never observed
  EXPECT_EQ(d.at(2, 63 - 2), kUnknownRgb);  // neighbour of the free cell
  EXPECT_EQ(d.at(100, 100), kUnknownRgb);   // outside every chunk
  EXPECT_EQ(d.at(255, 255), kUnknownRgb);
}

TEST(TileRenderer, EmptyMapTileIsUnknown) {
  WorldGridMapSource g(0.05);
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  const Decoded d = RenderAndDecode(g, p, 0, 0, 0);
  ASSERT_EQ(d.rgb.size(), 256u * 256u * 3u);
  for (int py = 0; py < kN; py += 17)
    for (int px = 0; px < kN; px += 13) {
      ASSERT_EQ(d.at(px, py), kUnknownRgb);
    }
}

TEST(TileRenderer, CoarseZoomIsTheMeanOfObservedCells) {
  WorldGridMapSource g(0.1);
  Set(g, 0, 0, 20.0f);
  Set(g, 319, 63, -20.0f);  // bounds [0, 320) x [0, 64): Z = 1, origin (0, 64)
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  ASSERT_EQ(p.maxZoom(), 1);
  ASSERT_EQ(p.originX(), 0);
  ASSERT_EQ(p.originTop(), 64);
  // At zoom 0 pixel (px, py) covers cells x in [2px, 2px+2), y in [64-2py-2, 64-2py).
  // Pixel (0, 0): cells (0..1, 62..63): free + occupied -> mean 0 -> p = 0.5.
  Set(g, 0, 63, -20.0f);
  Set(g, 1, 62, 20.0f);
  // Pixel (1, 0): cells (2..3, 62..63): one free cell, three unknown -> free.
  Set(g, 3, 62, -20.0f);
  // Pixel (2, 0): cells (4..5, 62..63): L = -1 and L = 3 -> mean 1.
  Set(g, 4, 63, -1.0f);
  Set(g, 5, 63, 3.0f);
  // Pixel (3, 0): cells (6..7, 62..63): all unknown.
  // Pixel (0, 31): cells (0..1, 0..1): (0, 0) and (1, 0) occupied.
  Set(g, 1, 0, 20.0f);
  // Pixel (159, 0): cells (318..319, 62..63): both free.
  Set(g, 318, 62, -20.0f);

  const Decoded d = RenderAndDecode(g, p, 0, 0, 0);
  EXPECT_EQ(d.at(0, 0), (Rgb{127, 127, 127}));
  EXPECT_EQ(d.at(1, 0), kWhite);
  EXPECT_EQ(d.at(2, 0), Grey(182));
  EXPECT_EQ(d.at(3, 0), kUnknownRgb);
  EXPECT_EQ(d.at(0, 31), kBlack);
  EXPECT_EQ(d.at(0, 32), kUnknownRgb);  // below the map
  EXPECT_EQ(d.at(159, 0), kWhite);
  EXPECT_EQ(d.at(100, 0), kUnknownRgb);

  // The same cells at the finest zoom, tile 1/0/0: one cell per pixel.
  const Decoded f = RenderAndDecode(g, p, 1, 0, 0);
  EXPECT_EQ(f.at(0, 0), kWhite);  // cell (0, 63)
  EXPECT_EQ(f.at(1, 1), kBlack);  // cell (1, 62)
  EXPECT_EQ(f.at(0, 1), kUnknownRgb);
  // Cell (318, 62) is in tile 1/1/0 at pixel (318 - 256, 1).
  const Decoded f2 = RenderAndDecode(g, p, 1, 1, 0);
  EXPECT_EQ(f2.at(62, 1), kWhite);
}

// Every tile of every zoom equals the per-cell definition, for both reductions: the
// mean of the observed cells under each pixel (get() per cell), or walls first (their
// maximum when it reaches kWallLogOdds, else the mean); unknown when none.
TEST(TileRenderer, MatchesPerCellReference) {
  WorldGridMapSource g(0.05);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> chunk_pos(-8, 7);
  std::uniform_real_distribution<float> val(-6.0f, 6.0f);
  std::vector<float> values(WorldGrid::kChunkCells * WorldGrid::kChunkCells);
  for (int c = 0; c < 40; ++c) {
    for (float& v : values) v = (rng() % 3 == 0) ? WorldGrid::kUnknown : val(rng);
    g.setChunk({chunk_pos(rng), chunk_pos(rng)}, values.data());
  }
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  ASSERT_GE(p.maxZoom(), 2);  // 16 chunks = 1024 cells wide
  ASSERT_LE(p.maxZoom(), 3);
  g.read([&](const WorldGrid& grid) {
    for (int z = 0; z <= p.maxZoom(); ++z) {
      const int n = 1 << z;
      for (int ty = 0; ty < n; ++ty) {
        for (int tx = 0; tx < n; ++tx) {
          for (const BlockReduction reduction : {BlockReduction::kMean, BlockReduction::kMax}) {
          auto got = RenderTileIndices(g, p, z, tx, ty, reduction);
          ASSERT_TRUE(got.ok());
          const TileRect r = *p.tileCells(z, tx, ty);
          for (int py = 0; py < kN; ++py) {
            for (int px = 0; px < kN; ++px) {
              const CellBounds b = r.pixelCells(px, py);
              double sum = 0;
              int count = 0;
              float biggest = -std::numeric_limits<float>::infinity();
              for (int64_t iy = b.min_y; iy < b.max_y; ++iy)
                for (int64_t ix = b.min_x; ix < b.max_x; ++ix) {
                  const float v = grid.get(ix, iy);
                  if (!std::isnan(v)) {
                    sum += v;
                    ++count;
                    biggest = std::max(biggest, v);
                  }
                }
              float m = count == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(sum / count);
              if (reduction == BlockReduction::kMax && count > 0 && biggest >= kWallLogOdds) m = biggest;
              ASSERT_EQ((*got)[static_cast<size_t>(py * kN + px)], PaletteIndexOf(m))
                  << "tile " << z << "/" << tx << "/" << ty << " pixel " << px << "," << py << " reduction "
                  << static_cast<int>(reduction);
            }
          }
          }
        }
      }
    }
  });
}

TEST(TileRenderer, Errors) {
  WorldGridMapSource g(0.1);
  Set(g, 0, 0, 1.0f);
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  auto out = RenderTilePng(g, p, 1, 0, 0, BlockReduction::kMean);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kOutOfRange);
  out = RenderTilePng(g, p, 0, 0, -1, BlockReduction::kMean);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kOutOfRange);

  TileRenderOptions bad;
  bad.zlib_level = 10;
  out = RenderTilePng(g, p, 0, 0, 0, BlockReduction::kMean, bad);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kInvalidArgument);

  auto enc = EncodeTilePng(std::vector<uint8_t>(10, 0));
  ASSERT_FALSE(enc.ok());
  EXPECT_EQ(enc.error().kind, ErrorKind::kInvalidArgument);
  enc = EncodeTilePng(std::vector<uint8_t>(kN * kN, 251));  // past the palette
  ASSERT_FALSE(enc.ok());
  EXPECT_EQ(enc.error().kind, ErrorKind::kInvalidArgument);
  enc = EncodePalettePng(std::vector<uint8_t>(6, 0), 2, 4);  // 2 x 4 != 6
  ASSERT_FALSE(enc.ok());
  EXPECT_EQ(enc.error().kind, ErrorKind::kInvalidArgument);
  // An unaligned pyramid cannot be rendered from levels.
  out = RenderTilePng(g, TilePyramid::Make(1, 1, 0), 0, 0, 0, BlockReduction::kMean);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kInvalidArgument);
}

TEST(TileRenderer, AnySizePalettePng) {
  std::vector<uint8_t> idx(3 * 2, 0);
  idx[1] = 249;
  idx[5] = kUnknownIndex;
  auto png = EncodePalettePng(idx, 3, 2);
  ASSERT_TRUE(png.ok());
  const Decoded d = DecodePng(*png);
  ASSERT_EQ(d.width, 3u);
  ASSERT_EQ(d.height, 2u);
  EXPECT_EQ(d.at(0, 0), kWhite);
  EXPECT_EQ(d.at(1, 0), kBlack);
  EXPECT_EQ(d.at(2, 1), kUnknownRgb);
}

// A tile with every cell known renders, and the same map gives the same bytes (the
// ETag is a hash of them). Its speed is measured by deploy/bench/tiles_wrk.sh and
// tessera_tile_bench (docs/gateway.md), never asserted here.
TEST(TileRenderer, DenseTileRendersTheSameBytesEachTime) {
  WorldGridMapSource g(0.05);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> val(-4.0f, 4.0f);
  for (int64_t iy = 0; iy < 256; ++iy)
    for (int64_t ix = 0; ix < 256; ++ix) g.add(ix, iy, val(rng), kClamp);
  const TilePyramid p = TilePyramid::FitAligned(g.bounds());
  auto first = RenderTilePng(g, p, 0, 0, 0, BlockReduction::kMean);
  ASSERT_TRUE(first.ok());
  ASSERT_GT(first->size(), 8u);
  EXPECT_EQ(std::memcmp(first->data(), "\x89PNG\r\n\x1a\n", 8), 0);
  for (int i = 0; i < 3; ++i) {
    auto again = RenderTilePng(g, p, 0, 0, 0, BlockReduction::kMean);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(*again, *first);
  }
}

}  // namespace
}  // namespace tessera
