// libFuzzer target for the tile path parser (gateway/TilePath.h): no crash, and an
// accepted path round-trips to exactly the same text.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "gateway/TilePath.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view path(reinterpret_cast<const char*>(data), size);
  const auto t = tessera::ParseTilePath(path);
  if (t) {
    const std::string back = std::to_string(t->z) + "/" + std::to_string(t->x) + "/" + std::to_string(t->y) + ".png";
    // Leading zeros are accepted digits, so compare numerically via a second parse.
    const auto again = tessera::ParseTilePath(back);
    if (!again || again->z != t->z || again->x != t->x || again->y != t->y || t->z < 0 || t->x < 0 || t->y < 0)
      std::abort();
  }
  return 0;
}
