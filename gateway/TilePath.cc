#include "gateway/TilePath.h"

#include <charconv>

namespace tessera {

namespace {
bool ParseIndex(std::string_view s, int& out) {
  if (s.empty()) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}
}  // namespace

std::optional<TileAddress> ParseTilePath(std::string_view rest) {
  constexpr std::string_view kExt = ".png";
  if (rest.size() < kExt.size() || rest.substr(rest.size() - kExt.size()) != kExt) return std::nullopt;
  rest.remove_suffix(kExt.size());
  const size_t a = rest.find('/');
  if (a == std::string_view::npos) return std::nullopt;
  const size_t b = rest.find('/', a + 1);
  if (b == std::string_view::npos || rest.find('/', b + 1) != std::string_view::npos) return std::nullopt;
  TileAddress t;
  if (ParseIndex(rest.substr(0, a), t.z) && ParseIndex(rest.substr(a + 1, b - a - 1), t.x) &&
      ParseIndex(rest.substr(b + 1), t.y))
    return t;
  return std::nullopt;
}

}  // namespace tessera
