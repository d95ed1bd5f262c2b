#pragma once
// A rectangle of world cells, half-open: [min_x, max_x) x [min_y, max_y).
#include <algorithm>
#include <cstdint>

namespace tessera {

struct CellBounds {
  int64_t min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  bool empty() const { return max_x <= min_x || max_y <= min_y; }
};

// The smallest bounds holding both (an empty one adds nothing).
inline CellBounds Union(const CellBounds& a, const CellBounds& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.min_x, b.min_x), std::min(a.min_y, b.min_y), std::max(a.max_x, b.max_x),
          std::max(a.max_y, b.max_y)};
}

// The cells in both; the canonical empty bounds {} when they do not overlap.
inline CellBounds Intersect(const CellBounds& a, const CellBounds& b) {
  const CellBounds c{std::max(a.min_x, b.min_x), std::max(a.min_y, b.min_y),
                     std::min(a.max_x, b.max_x), std::min(a.max_y, b.max_y)};
  return c.empty() ? CellBounds{} : c;
}

}  // namespace tessera
