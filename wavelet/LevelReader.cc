// WaveletMap's coarse reads: readLevel (the scaling coefficients of one level with the
// observed fraction of each block, what the tile pyramid reads) and observedCount.
#include <algorithm>
#include <cmath>

#include "wavelet/HaarStep.h"
#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletNodes.h"

namespace tessera {

using namespace wavelet_detail;

// Read-only walks over the tree: observed counts and one level's blocks.
struct LevelReader {
  const WaveletMap& m;

  uint64_t count(const InnerNode& n, int level) const {
    if (level <= 15) return n.observed_count;
    uint64_t c = 0;
    for (int q = 0; q < 4; ++q) {
      if (n.child_mask & (1u << q))
        c += count(m.inner_.slots[n.children + static_cast<uint32_t>(Rank(n.child_mask, q))], level - 1);
      else if (n.observed & (1u << q))
        c += CellsAt(level - 1);
    }
    return c;
  }

  // readLevel for target level t < root level.
  struct Target {
    int t;
    CellBounds region;
    float* out;
    float* frac;
    int64_t width;
  };
  void put(const Target& g, int64_t jx, int64_t jy, double v, double f) const {
    const size_t i = static_cast<size_t>((jy - g.region.min_y) * g.width + (jx - g.region.min_x));
    g.out[i] = static_cast<float>(v);
    if (g.frac != nullptr) g.frac[i] = static_cast<float>(f);
  }
  // Fills the level-t blocks of a uniform block of `level` at (bx, by) that the region holds.
  void fillUniform(const Target& g, int level, int64_t bx, int64_t by, double v, bool obs) const {
    const int64_t n = int64_t{1} << (level - g.t);
    const int64_t jx0 = std::max(bx >> g.t, g.region.min_x), jx1 = std::min((bx >> g.t) + n, g.region.max_x);
    const int64_t jy0 = std::max(by >> g.t, g.region.min_y), jy1 = std::min((by >> g.t) + n, g.region.max_y);
    for (int64_t jy = jy0; jy < jy1; ++jy)
      for (int64_t jx = jx0; jx < jx1; ++jx) put(g, jx, jy, v, obs ? 1.0 : 0.0);
  }
  bool meets(const Target& g, int level, int64_t bx, int64_t by) const {
    const int64_t n = int64_t{1} << std::max(level - g.t, 0);
    const int64_t jx = bx >> g.t, jy = by >> g.t;
    return jx < g.region.max_x && jx + n > g.region.min_x && jy < g.region.max_y && jy + n > g.region.min_y;
  }
  void read(const Target& g, const InnerNode& n, int level, int64_t bx, int64_t by, double s) const {
    double cs[4];
    haar::Inverse(s, n.d, cs);
    const int64_t half = int64_t{1} << (level - 1);
    const int cl = level - 1;
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
      if (!meets(g, cl, cbx, cby)) continue;
      const bool present = n.child_mask & (1u << q);
      const uint32_t idx = present ? n.children + static_cast<uint32_t>(Rank(n.child_mask, q)) : 0;
      if (level == 2) {
        const unsigned nibble = (n.observed >> (4 * q)) & 0xFu;
        if (g.t == 1) {
          put(g, cbx >> 1, cby >> 1, cs[q], Popcount(nibble) / 4.0);
        } else if (!present) {
          fillUniform(g, 1, cbx, cby, cs[q], nibble == 0xF);
        } else {
          double c[4];
          haar::Inverse(cs[q], m.fine_.slots[idx].d, c);
          for (int j = 0; j < 4; ++j) {
            const int64_t ix = cbx + (j & 1), iy = cby + (j >> 1);
            if (ix >= g.region.min_x && ix < g.region.max_x && iy >= g.region.min_y && iy < g.region.max_y)
              put(g, ix, iy, c[j], (nibble >> j) & 1u);
          }
        }
        continue;
      }
      if (!present) {
        fillUniform(g, cl, cbx, cby, cs[q], (n.observed >> q) & 1u);
      } else if (cl == g.t) {
        put(g, cbx >> g.t, cby >> g.t, cs[q],
            static_cast<double>(count(m.inner_.slots[idx], cl)) / static_cast<double>(CellsAt(cl)));
      } else {
        read(g, m.inner_.slots[idx], cl, cbx, cby, cs[q]);
      }
    }
  }
};

int64_t WaveletMap::observedCount() const { return static_cast<int64_t>(LevelReader{*this}.count(root_, root_level_)); }

Status WaveletMap::readLevel(int level, const CellBounds& region, float* out, float* observed_fraction) const {
  if (level < 0 || level > 62) return MakeError(ErrorKind::kInvalidArgument, "level must be in [0, 62]");
  if (region.empty()) return MakeError(ErrorKind::kInvalidArgument, "region is empty");
  if (out == nullptr) return MakeError(ErrorKind::kInvalidArgument, "out is null");
  const int64_t w = region.max_x - region.min_x, h = region.max_y - region.min_y;
  if (w > (int64_t{1} << 31) || h > (int64_t{1} << 31) || w * h > (int64_t{1} << 40))
    return MakeError(ErrorKind::kOutOfRange, "region is too large");
  const size_t count = static_cast<size_t>(w * h);
  std::fill(out, out + count, 0.0f);
  if (observed_fraction != nullptr) std::fill(observed_fraction, observed_fraction + count, 0.0f);
  LevelReader walker{*this};
  const int L = root_level_;
  const int64_t o = -(int64_t{1} << (L - 1));
  if (level >= L) {
    // Each root child (aligned, level L - 1) lies inside exactly one block of this level.
    double cs[4];
    haar::Inverse(root_scaling_, root_.d, cs);
    const int64_t half = int64_t{1} << (L - 1);
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = o + (q & 1) * half, cby = o + (q >> 1) * half;
      const int64_t jx = cbx >> std::min(level, 62), jy = cby >> std::min(level, 62);
      if (jx < region.min_x || jx >= region.max_x || jy < region.min_y || jy >= region.max_y) continue;
      uint64_t c = 0;
      if (root_.child_mask & (1u << q)) {
        const uint32_t idx = root_.children + static_cast<uint32_t>(Rank(root_.child_mask, q));
        c = L == 2 ? static_cast<uint64_t>(Popcount((root_.observed >> (4 * q)) & 0xFu))
                   : walker.count(inner_.slots[idx], L - 1);
      } else if (L == 2) {
        c = static_cast<uint64_t>(Popcount((root_.observed >> (4 * q)) & 0xFu));
      } else if (root_.observed & (1u << q)) {
        c = CellsAt(L - 1);
      }
      const size_t i = static_cast<size_t>((jy - region.min_y) * w + (jx - region.min_x));
      out[i] += static_cast<float>(std::ldexp(cs[q], -2 * (level - (L - 1))));
      if (observed_fraction != nullptr)
        observed_fraction[i] += static_cast<float>(std::ldexp(static_cast<double>(c), -2 * level));
    }
    return OkStatus();
  }
  LevelReader::Target g{level, region, out, observed_fraction, w};
  walker.read(g, root_, L, o, o, root_scaling_);
  return OkStatus();
}

}  // namespace tessera
