#pragma once
// Parsing of tile request paths, "{z}/{x}/{y}.png" after "/tiles/" (pure, fuzzed).
#include <optional>
#include <string_view>

namespace tessera {

struct TileAddress {
  int z = 0, x = 0, y = 0;
};

// Plain decimal digits that fit an int in each of exactly three segments and the
// ".png" suffix; signs, spaces, hex, empty segments and overflow are malformed.
std::optional<TileAddress> ParseTilePath(std::string_view rest);

}  // namespace tessera
