#pragma once
// Palette indices of the gateway's 8-bit palette PNGs (tiles and /map.png,
// docs/tiles.md), for the multi-process tests that compare what was served.
#include <png.h>

#include <cstring>
#include <string>
#include <vector>

namespace tessera {

// Palette indices of an 8-bit palette PNG (the tile format, docs/tiles.md), with its size.
struct Indexed {
  int width = 0, height = 0;
  std::vector<uint8_t> px;
};
inline Indexed DecodeIndices(const std::string& png) {
  Indexed out;
  png_structp p = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(p);
  struct Src {
    const std::string* s;
    size_t pos;
  } src{&png, 0};
  if (setjmp(png_jmpbuf(p))) {
    png_destroy_read_struct(&p, &info, nullptr);
    return {};
  }
  png_set_read_fn(p, &src, [](png_structp pp, png_bytep o, png_size_t len) {
    auto* s = static_cast<Src*>(png_get_io_ptr(pp));
    if (s->pos + len > s->s->size()) png_error(pp, "short");
    std::memcpy(o, s->s->data() + s->pos, len);
    s->pos += len;
  });
  png_read_info(p, info);
  if (png_get_color_type(p, info) != PNG_COLOR_TYPE_PALETTE || png_get_bit_depth(p, info) != 8) {
    png_destroy_read_struct(&p, &info, nullptr);
    return {};
  }
  out.width = static_cast<int>(png_get_image_width(p, info));
  out.height = static_cast<int>(png_get_image_height(p, info));
  out.px.resize(static_cast<size_t>(out.width) * static_cast<size_t>(out.height));
  std::vector<png_bytep> rows(static_cast<size_t>(out.height));
  for (int y = 0; y < out.height; ++y) rows[static_cast<size_t>(y)] = out.px.data() + static_cast<size_t>(y) * out.width;
  png_read_image(p, rows.data());
  png_destroy_read_struct(&p, &info, nullptr);
  return out;
}


}  // namespace tessera
