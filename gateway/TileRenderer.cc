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

std::array<Rgb, kPaletteSize> MakePalette() {
  std::array<Rgb, kPaletteSize> p{};
  for (int i = 0; i < kGreyLevels; ++i) {
    const auto g = static_cast<uint8_t>(255 - std::lround(i * 255.0 / (kGreyLevels - 1)));
    p[static_cast<size_t>(i)] = {g, g, g};
  }
  p[kUnknownIndex] = kUnknownRgb;
  return p;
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
bool WritePng(png_structp png, png_infop info, PngWriteState* st, const uint8_t* pixels, int width, int height,
              const png_color* palette, int level) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, st, PngOnWrite, PngOnFlush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, PNG_COLOR_TYPE_PALETTE, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_PLTE(png, info, palette, kPaletteSize);
  png_set_compression_level(png, level);
  // Row filters do not help palette images (indices are not magnitudes) and cost time.
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
  png_write_info(png, info);
  for (int row = 0; row < height; ++row) png_write_row(png, pixels + static_cast<size_t>(row) * static_cast<size_t>(width));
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
  // p >= 0, so adding 0.5 and truncating is round-half-away-from-zero, as lround,
  // without lround's library call (a fifth of a tile's render time).
  const long i = static_cast<long>(p * (kGreyLevels - 1) + 0.5);
  return static_cast<uint8_t>(std::clamp<long>(i, 0, kGreyLevels - 1));
}

Status TileRenderOptions::validate() const {
  if (zlib_level < 0 || zlib_level > 9) {
    return MakeError(ErrorKind::kInvalidArgument, "zlib_level " + std::to_string(zlib_level) + " outside [0, 9]");
  }
  return OkStatus();
}

Expected<std::vector<uint8_t>> RenderTileIndices(const MapSource& source, const TilePyramid& pyramid, int z, int x,
                                                 int y, BlockReduction reduction) {
  auto b = pyramid.tileBlocks(z, x, y);
  if (!b) return b.error();
  std::vector<float> values(static_cast<size_t>(kN) * kN);
  if (Status s = source.readLevel(b->level, b->blocks, reduction, values.data()); !s) return s.error();
  std::vector<uint8_t> indices(values.size());
  // readLevel's row 0 is the southmost block row, a tile's row 0 the northmost.
  for (int row = 0; row < kN; ++row) {
    const float* src = &values[static_cast<size_t>(kN - 1 - row) * kN];
    std::transform(src, src + kN, &indices[static_cast<size_t>(row) * kN], PaletteIndexOf);
  }
  return indices;
}

Expected<std::vector<uint8_t>> EncodeTilePng(const std::vector<uint8_t>& indices, const TileRenderOptions& options) {
  return EncodePalettePng(indices, kN, kN, options);
}

Expected<std::vector<uint8_t>> EncodePalettePng(const std::vector<uint8_t>& indices, int width, int height,
                                                const TileRenderOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  // PNG's limit is 2^31 - 1 per side; the product bound keeps the vector honest.
  if (width < 1 || height < 1 || indices.size() != static_cast<size_t>(width) * static_cast<size_t>(height)) {
    return MakeError(ErrorKind::kInvalidArgument, "image has " + std::to_string(indices.size()) +
                                                      " pixels, expected " + std::to_string(width) + " x " +
                                                      std::to_string(height));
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
  const bool ok = WritePng(png, info, &st, indices.data(), width, height, palette.data(), options.zlib_level);
  png_destroy_write_struct(&png, &info);
  if (!ok) return MakeError(ErrorKind::kIo, std::string("PNG encoding failed: ") + st.message);
  return out;
}

Expected<std::vector<uint8_t>> RenderTilePng(const MapSource& source, const TilePyramid& pyramid, int z, int x, int y,
                                             BlockReduction reduction, const TileRenderOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  auto indices = RenderTileIndices(source, pyramid, z, x, y, reduction);
  if (!indices) return indices.error();
  return EncodeTilePng(*indices, options);
}

}  // namespace tessera
