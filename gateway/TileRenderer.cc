#include "gateway/TileRenderer.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/LogOdds.h"

namespace tessera {

namespace {

constexpr int kN = TilePyramid::kTilePx;
constexpr int64_t kC = WorldGrid::kChunkCells;

std::array<Rgb, kPaletteSize> MakePalette() {
  std::array<Rgb, kPaletteSize> p{};
  for (int i = 0; i < kGreyLevels; ++i) {
    const auto g = static_cast<uint8_t>(255 - std::lround(i * 255.0 / (kGreyLevels - 1)));
    p[static_cast<size_t>(i)] = {g, g, g};
  }
  p[kUnknownIndex] = kUnknownRgb;
  return p;
}

int64_t FloorDiv(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

int64_t ClampToInt32(int64_t v) {
  return std::clamp<int64_t>(v, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max());
}

// libpng reports errors through callbacks; these keep it silent (libraries never
// print) and carry the message back to EncodeTilePng.
struct PngWriteState {
  std::vector<uint8_t>* out = nullptr;
  char message[200] = {};
};

void PngOnError(png_structp png, png_const_charp msg) {
  auto* st = static_cast<PngWriteState*>(png_get_error_ptr(png));
  std::snprintf(st->message, sizeof st->message, "%s", msg != nullptr ? msg : "unknown libpng error");
  png_longjmp(png, 1);
}

void PngOnWarning(png_structp, png_const_charp) {}

void PngOnWrite(png_structp png, png_bytep data, size_t n) {
  auto* st = static_cast<PngWriteState*>(png_get_io_ptr(png));
  bool ok = true;
  try {
    st->out->insert(st->out->end(), data, data + n);
  } catch (...) {
    ok = false;
  }
  // png_error longjmps: never from inside a catch block.
  if (!ok) png_error(png, "out of memory");
}

void PngOnFlush(png_structp) {}

// Only trivially destructible locals here: libpng's errors longjmp out of it.
bool WritePng(png_structp png, png_infop info, PngWriteState* st, const uint8_t* pixels, const png_color* palette,
              int level) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, st, PngOnWrite, PngOnFlush);
  png_set_IHDR(png, info, kN, kN, 8, PNG_COLOR_TYPE_PALETTE, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_PLTE(png, info, palette, kPaletteSize);
  png_set_compression_level(png, level);
  // Row filters do not help palette images (indices are not magnitudes) and cost time.
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
  png_write_info(png, info);
  for (int row = 0; row < kN; ++row) png_write_row(png, pixels + static_cast<size_t>(row) * kN);
  png_write_end(png, nullptr);
  return true;
}

}  // namespace

const std::array<Rgb, kPaletteSize>& TilePalette() {
  static const std::array<Rgb, kPaletteSize> palette = MakePalette();
  return palette;
}

uint8_t PaletteIndexOf(float log_odds) {
  if (std::isnan(log_odds)) return kUnknownIndex;
  // Computed, not searched: a binary search over the 249 log-odds thresholds was
  // slower (mispredicted branches) than one exp per pixel.
  const double p = ProbabilityFromLogOdds(log_odds);
  const long i = std::lround(p * (kGreyLevels - 1));
  return static_cast<uint8_t>(std::clamp<long>(i, 0, kGreyLevels - 1));
}

Status TileRenderOptions::validate() const {
  if (zlib_level < 0 || zlib_level > 9) {
    return MakeError(ErrorKind::kInvalidArgument, "zlib_level " + std::to_string(zlib_level) + " outside [0, 9]");
  }
  return OkStatus();
}

Expected<std::vector<uint8_t>> RenderTileIndices(const WorldGrid& grid, const TilePyramid& pyramid, int z, int x,
                                                 int y) {
  auto rect = pyramid.tileCells(z, x, y);
  if (!rect) return rect.error();
  const CellBounds& tb = rect->cells;
  const int shift = pyramid.maxZoom() - z;  // cells_per_px = 1 << shift

  // Per pixel: the maximum log-odds over the known cells of its block, NaN if none.
  std::vector<float> maxv(static_cast<size_t>(kN) * kN, WorldGrid::kUnknown);

  const auto visit = [&](ChunkKey k, const WorldGrid::Chunk& c) {
    const int64_t bx = int64_t{k.cx} * kC, by = int64_t{k.cy} * kC;
    const int64_t lx0 = std::max<int64_t>(tb.min_x - bx, 0), lx1 = std::min<int64_t>(tb.max_x - bx, kC);
    const int64_t ly0 = std::max<int64_t>(tb.min_y - by, 0), ly1 = std::min<int64_t>(tb.max_y - by, kC);
    for (int64_t ly = ly0; ly < ly1; ++ly) {
      const int64_t py = (tb.max_y - 1 - (by + ly)) >> shift;  // y down: top row is max_y - 1
      float* row = &maxv[static_cast<size_t>(py * kN)];
      const float* src = &c[static_cast<size_t>(ly * kC)];
      for (int64_t lx = lx0; lx < lx1; ++lx) {
        const float v = src[lx];
        float& m = row[(bx + lx - tb.min_x) >> shift];
        if (v > m || std::isnan(m)) m = v;  // NaN v never wins over a known m
      }
    }
  };

  // Chunks the tile overlaps, clamped to the int32 key range.
  const int64_t cx0 = ClampToInt32(FloorDiv(tb.min_x, kC)), cx1 = ClampToInt32(FloorDiv(tb.max_x - 1, kC));
  const int64_t cy0 = ClampToInt32(FloorDiv(tb.min_y, kC)), cy1 = ClampToInt32(FloorDiv(tb.max_y - 1, kC));
  const uint64_t nx = static_cast<uint64_t>(cx1 - cx0 + 1), ny = static_cast<uint64_t>(cy1 - cy0 + 1);
  // Coarse tiles can span millions of chunk slots over a sparse map: then walking
  // the existing chunks is cheaper than looking every slot up.
  const uint64_t chunks = grid.chunkCount();
  if (nx <= chunks && ny <= chunks && nx * ny <= chunks) {
    for (int64_t cy = cy0; cy <= cy1; ++cy) {
      for (int64_t cx = cx0; cx <= cx1; ++cx) {
        const ChunkKey k{static_cast<int32_t>(cx), static_cast<int32_t>(cy)};
        if (const WorldGrid::Chunk* c = grid.findChunk(k)) visit(k, *c);
      }
    }
  } else {
    grid.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
      if (k.cx >= cx0 && k.cx <= cx1 && k.cy >= cy0 && k.cy <= cy1) visit(k, c);
    });
  }

  std::vector<uint8_t> indices(maxv.size());
  std::transform(maxv.begin(), maxv.end(), indices.begin(), PaletteIndexOf);
  return indices;
}

Expected<std::vector<uint8_t>> EncodeTilePng(const std::vector<uint8_t>& indices, const TileRenderOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  if (indices.size() != static_cast<size_t>(kN) * kN) {
    return MakeError(ErrorKind::kInvalidArgument, "tile has " + std::to_string(indices.size()) +
                                                      " pixels, expected " + std::to_string(kN * kN));
  }
  for (uint8_t i : indices) {
    if (i >= kPaletteSize) {
      return MakeError(ErrorKind::kInvalidArgument, "palette index " + std::to_string(i) + " >= " +
                                                        std::to_string(kPaletteSize));
    }
  }
  static const std::array<png_color, kPaletteSize> palette = [] {
    std::array<png_color, kPaletteSize> p{};
    for (size_t i = 0; i < p.size(); ++i) p[i] = {TilePalette()[i].r, TilePalette()[i].g, TilePalette()[i].b};
    return p;
  }();

  std::vector<uint8_t> out;
  out.reserve(8192);
  PngWriteState st;
  st.out = &out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &st, PngOnError, PngOnWarning);
  if (png == nullptr) return MakeError(ErrorKind::kIo, "png_create_write_struct failed");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return MakeError(ErrorKind::kIo, "png_create_info_struct failed");
  }
  const bool ok = WritePng(png, info, &st, indices.data(), palette.data(), options.zlib_level);
  png_destroy_write_struct(&png, &info);
  if (!ok) return MakeError(ErrorKind::kIo, std::string("PNG encoding failed: ") + st.message);
  return out;
}

Expected<std::vector<uint8_t>> RenderTilePng(const WorldGrid& grid, const TilePyramid& pyramid, int z, int x, int y,
                                             const TileRenderOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  auto indices = RenderTileIndices(grid, pyramid, z, x, y);
  if (!indices) return indices.error();
  return EncodeTilePng(*indices, options);
}

}  // namespace tessera
