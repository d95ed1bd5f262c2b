#include "wavelet/WaveletMap.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/Check.h"
#include "wavelet/HaarStep.h"
#include "wavelet/WaveletNodes.h"
#include "wavelet/WaveletUpdater.h"

namespace tessera {

using namespace wavelet_detail;

Status WaveletMapOptions::validate() const {
  if (!std::isfinite(cell_m) || !(cell_m >= 1e-4) || cell_m > 1e3)
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.0001, 1000] m");
  return OkStatus();
}

namespace {

// A dense patch: linear (add) or clamped (fuse). A summed-area table of "delta != 0"
// lets blocks with nothing to add be skipped in O(1).
struct PatchPolicy {
  CellBounds bounds;
  const float* values;
  int64_t width;
  bool clamped;
  double clamp;
  std::vector<uint32_t> sat;  // (width + 1) x (height + 1)

  PatchPolicy(const CellBounds& b, const float* v, bool c, double limit)
      : bounds(b), values(v), width(b.max_x - b.min_x), clamped(c), clamp(limit) {
    const int64_t h = b.max_y - b.min_y;
    sat.assign(static_cast<size_t>((width + 1) * (h + 1)), 0u);
    for (int64_t y = 0; y < h; ++y) {
      uint32_t row = 0;
      for (int64_t x = 0; x < width; ++x) {
        row += values[y * width + x] != 0.0f ? 1u : 0u;
        sat[static_cast<size_t>((y + 1) * (width + 1) + x + 1)] = sat[static_cast<size_t>(y * (width + 1) + x + 1)] + row;
      }
    }
  }
  uint32_t at(int64_t x, int64_t y) const { return sat[static_cast<size_t>(y * (width + 1) + x)]; }

  Action classify(int level, int64_t bx, int64_t by, bool uniform, double value) const {
    const Action keep = clamped ? KeepOrSnap(uniform, value, clamp, kAtClampRelTolerance * clamp) : Action{};
    const int64_t size = int64_t{1} << level;
    const int64_t x0 = std::max(bx, bounds.min_x) - bounds.min_x, x1 = std::min(bx + size, bounds.max_x) - bounds.min_x;
    const int64_t y0 = std::max(by, bounds.min_y) - bounds.min_y, y1 = std::min(by + size, bounds.max_y) - bounds.min_y;
    if (x0 >= x1 || y0 >= y1) return keep;
    const uint32_t count = at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
    return count == 0 ? keep : Action{Action::kRecurse, 0.0};
  }
  bool cell(int64_t ix, int64_t iy, double& v) const {
    if (clamped) v = SnapToClamp(v, clamp, kAtClampRelTolerance * clamp);
    if (ix < bounds.min_x || ix >= bounds.max_x || iy < bounds.min_y || iy >= bounds.max_y) return false;
    const float u = values[(iy - bounds.min_y) * width + (ix - bounds.min_x)];
    if (u == 0.0f) return false;
    v = clamped ? std::clamp(v + u, -clamp, clamp) : v + u;
    return true;
  }
};

}  // namespace

// =======================================================================================
// Construction, growth, updates

WaveletMap::WaveletMap(WaveletMapOptions options) : cell_m_(options.cell_m) { TESSERA_CHECK(options.validate().ok()); }

CellBounds WaveletMap::rootBounds() const {
  const int64_t h = int64_t{1} << (root_level_ - 1);
  return {-h, -h, h, h};
}

Status WaveletMap::ensureCovers(const CellBounds& b) {
  const int64_t limit = int64_t{1} << (kMaxRootLevel - 1);
  if (b.min_x < -limit || b.min_y < -limit || b.max_x > limit || b.max_y > limit)
    return MakeError(ErrorKind::kOutOfRange, "cells [" + std::to_string(b.min_x) + ", " + std::to_string(b.max_x) +
                                                 ") x [" + std::to_string(b.min_y) + ", " + std::to_string(b.max_y) +
                                                 ") lie beyond the largest map (|index| <= 2^" +
                                                 std::to_string(kMaxRootLevel - 1) + ")");
  for (;;) {
    const CellBounds r = rootBounds();
    if (b.min_x >= r.min_x && b.min_y >= r.min_y && b.max_x <= r.max_x && b.max_y <= r.max_y) return OkStatus();
    grow();
  }
}

void WaveletMap::grow() {
  const int L = root_level_;
  TESSERA_CHECK(L < kMaxRootLevel);
  double cs[4];
  haar::Inverse(root_scaling_, root_.d, cs);
  InnerNode fresh[4];
  double fresh_s[4];
  uint8_t root_mask = 0;
  for (int q = 0; q < 4; ++q) {
    // The old child q sits in the corner of new child q that faces the origin.
    const int sub = 3 - q;
    InnerNode& n = fresh[q];
    const bool present = root_.child_mask & (1u << q);
    double c[4] = {0.0, 0.0, 0.0, 0.0};
    c[sub] = cs[q];
    double d[3];
    haar::Forward(c, fresh_s[q], d);
    for (int k = 0; k < 3; ++k) n.d[k] = static_cast<float>(d[k]);
    const uint32_t old_index = root_.children + static_cast<uint32_t>(Rank(root_.child_mask, q));
    if (L == 2) {
      n.observed = static_cast<uint16_t>(((root_.observed >> (4 * q)) & 0xF) << (4 * sub));
      if (present) {
        const FineNode old = fine_.slots[old_index];
        n.children = fine_.allocate(1);
        fine_.slots[n.children] = old;
        n.child_mask = static_cast<uint8_t>(1u << sub);
      }
      n.observed_count = static_cast<uint32_t>(Popcount(n.observed));
    } else {
      if (present) {
        const InnerNode old = inner_.slots[old_index];
        n.children = inner_.allocate(1);
        inner_.slots[n.children] = old;
        n.child_mask = static_cast<uint8_t>(1u << sub);
        n.observed_count = old.observed_count;
      } else if (root_.observed & (1u << q)) {
        n.observed = static_cast<uint16_t>(1u << sub);
        n.observed_count = static_cast<uint32_t>(CellsAt(L - 1));
      }
    }
    if (L > 15) n.observed_count = 0;
    if (!PrunableInner(n, L)) root_mask |= static_cast<uint8_t>(1u << q);
  }
  if (root_.child_mask != 0) {
    if (L == 2) fine_.release(root_.children, Popcount(root_.child_mask));
    else inner_.release(root_.children, Popcount(root_.child_mask));
  }
  InnerNode root;
  if (root_mask != 0) {
    root.children = inner_.allocate(Popcount(root_mask));
    root.child_mask = root_mask;
    int k = 0;
    for (int q = 0; q < 4; ++q)
      if (root_mask & (1u << q)) inner_.slots[root.children + static_cast<uint32_t>(k++)] = fresh[q];
  }
  // A pruned fresh child holds 3 unobserved quarters, so it is wholly unobserved.
  root.observed = 0;
  double s, d[3];
  haar::Forward(fresh_s, s, d);
  for (int k = 0; k < 3; ++k) root.d[k] = static_cast<float>(d[k]);
  root_ = root;
  root_level_ = L + 1;
  if (root_level_ <= 15) {
    uint64_t c = 0;
    for (int q = 0; q < 4; ++q) c += fresh[q].observed_count;
    root_.observed_count = static_cast<uint32_t>(c);
  }
  root_scaling_ = static_cast<float>(s);
}

namespace {
Status ValidatePatch(const CellBounds& b, const float* values) {
  if (b.empty()) return MakeError(ErrorKind::kInvalidArgument, "patch bounds are empty");
  if (values == nullptr) return MakeError(ErrorKind::kInvalidArgument, "patch values are null");
  const int64_t limit = int64_t{1} << 40;
  if (b.max_x - b.min_x > (int64_t{1} << 20) || b.max_y - b.min_y > (int64_t{1} << 20) ||
      (b.max_x - b.min_x) * (b.max_y - b.min_y) > (int64_t{1} << 31) || std::abs(b.min_x) > limit ||
      std::abs(b.min_y) > limit)
    return MakeError(ErrorKind::kOutOfRange, "patch is larger than 2^31 cells or 2^20 a side");
  const int64_t n = (b.max_x - b.min_x) * (b.max_y - b.min_y);
  for (int64_t i = 0; i < n; ++i)
    if (!std::isfinite(values[i]))
      return MakeError(ErrorKind::kInvalidArgument, "patch value " + std::to_string(i) + " is not finite");
  return OkStatus();
}
}  // namespace

Status WaveletMap::addDelta(int64_t ix, int64_t iy, float delta) {
  if (!std::isfinite(delta)) return MakeError(ErrorKind::kInvalidArgument, "delta is not finite");
  if (delta == 0.0f) return OkStatus();
  const int64_t limit = int64_t{1} << 40;
  if (std::abs(ix) > limit || std::abs(iy) > limit)
    return MakeError(ErrorKind::kOutOfRange, "cell index beyond 2^40");
  return addPatch({ix, iy, ix + 1, iy + 1}, &delta);
}

Status WaveletMap::addPatch(const CellBounds& bounds, const float* deltas) {
  if (auto s = ValidatePatch(bounds, deltas); !s) return s;
  if (auto s = ensureCovers(bounds); !s) return s;
  PatchPolicy p(bounds, deltas, false, 0.0);
  WaveletUpdater<PatchPolicy>{*this, p}.run();
  return OkStatus();
}

Status WaveletMap::fusePatch(const CellBounds& bounds, const float* updates, float clamp_log_odds) {
  if (!std::isfinite(clamp_log_odds) || !(clamp_log_odds > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
  if (auto s = ValidatePatch(bounds, updates); !s) return s;
  if (auto s = ensureCovers(bounds); !s) return s;
  PatchPolicy p(bounds, updates, true, clamp_log_odds);
  WaveletUpdater<PatchPolicy>{*this, p}.run();
  return OkStatus();
}

// =======================================================================================
// Reads (coarse views and observed counts: wavelet/LevelReader.cc)

float WaveletMap::cell(int64_t ix, int64_t iy) const {
  const CellBounds r = rootBounds();
  if (ix < r.min_x || ix >= r.max_x || iy < r.min_y || iy >= r.max_y) return 0.0f;
  double s = root_scaling_;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int level = root_level_;; --level) {
    const int64_t half = int64_t{1} << (level - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    s = haar::ChildOf(s, n->d, q);
    bx += qx * half;
    by += qy * half;
    if (!(n->child_mask & (1u << q))) return static_cast<float>(s);
    const uint32_t idx = n->children + static_cast<uint32_t>(Rank(n->child_mask, q));
    if (level == 2) {
      const int j = static_cast<int>((ix - bx) + 2 * (iy - by));
      return static_cast<float>(haar::ChildOf(s, fine_.slots[idx].d, j));
    }
    n = &inner_.slots[idx];
  }
}

bool WaveletMap::observed(int64_t ix, int64_t iy) const {
  const CellBounds r = rootBounds();
  if (ix < r.min_x || ix >= r.max_x || iy < r.min_y || iy >= r.max_y) return false;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int level = root_level_;; --level) {
    const int64_t half = int64_t{1} << (level - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    bx += qx * half;
    by += qy * half;
    if (level == 2) {
      const int j = static_cast<int>((ix - bx) + 2 * (iy - by));
      return (n->observed >> (4 * q + j)) & 1u;
    }
    if (!(n->child_mask & (1u << q))) return (n->observed >> q) & 1u;
    n = &inner_.slots[n->children + static_cast<uint32_t>(Rank(n->child_mask, q))];
  }
}

std::array<float, 3> WaveletMap::details(int level, int64_t jx, int64_t jy) const {
  if (level < 1 || level >= root_level_) return {0.0f, 0.0f, 0.0f};
  const CellBounds r = rootBounds();
  // The block's first cell; outside the root there is nothing.
  if (jx < (r.min_x >> level) || jx >= (r.max_x >> level) || jy < (r.min_y >> level) || jy >= (r.max_y >> level))
    return {0.0f, 0.0f, 0.0f};
  const int64_t ix = jx << level, iy = jy << level;
  const InnerNode* n = &root_;
  int64_t bx = r.min_x, by = r.min_y;
  for (int lv = root_level_; lv > level; --lv) {
    const int64_t half = int64_t{1} << (lv - 1);
    const int qx = ix - bx >= half ? 1 : 0, qy = iy - by >= half ? 1 : 0, q = qx + 2 * qy;
    bx += qx * half;
    by += qy * half;
    if (!(n->child_mask & (1u << q))) return {0.0f, 0.0f, 0.0f};
    const uint32_t idx = n->children + static_cast<uint32_t>(Rank(n->child_mask, q));
    if (lv == 2) {
      const FineNode& f = fine_.slots[idx];
      return {f.d[0], f.d[1], f.d[2]};
    }
    n = &inner_.slots[idx];
  }
  return {n->d[0], n->d[1], n->d[2]};
}

// =======================================================================================
// Maintenance

// The tree walks that rewrite nodes in place: prune, compress, compact.
struct MapMaintenance {
  WaveletMap& m;
  int64_t removed = 0;

  void prune(InnerNode& node, int level) {
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q)
        if ((mask & (1u << q)) && PrunableFine(kids[q], (node.observed >> (4 * q)) & 0xFu)) {
          mask &= static_cast<uint8_t>(~(1u << q));
          ++removed;
        }
      StoreGroup(m.fine_, node, mask, kids);
      return;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      if (!(mask & (1u << q))) continue;
      prune(kids[q], level - 1);
      if (PrunableInner(kids[q], level - 1)) {
        mask &= static_cast<uint8_t>(~(1u << q));
        if (kids[q].observed != 0) node.observed |= static_cast<uint16_t>(1u << q);
        ++removed;
      }
    }
    StoreGroup(m.inner_, node, mask, kids);
  }

  // Zeroes small details; returns the largest path sum of dropped |d| below `node`.
  double compress(InnerNode& node, int level, float threshold, double acc, int64_t& dropped) {
    auto drop = [&](float d[3]) {
      double sum = 0.0;
      for (int k = 0; k < 3; ++k)
        if (d[k] != 0.0f && std::abs(d[k]) < threshold) {
          sum += std::abs(d[k]);
          d[k] = 0.0f;
          ++dropped;
        }
      return sum;
    };
    acc += drop(node.d);
    double worst = acc;
    if (node.child_mask == 0) return worst;
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      for (int q = 0; q < 4; ++q)
        if (node.child_mask & (1u << q)) worst = std::max(worst, acc + drop(kids[q].d));
      StoreGroup(m.fine_, node, node.child_mask, kids);
      return worst;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    for (int q = 0; q < 4; ++q)
      if (node.child_mask & (1u << q)) worst = std::max(worst, compress(kids[q], level - 1, threshold, acc, dropped));
    StoreGroup(m.inner_, node, node.child_mask, kids);
    return worst;
  }

  // Copies the subtree of `node` into fresh pools (depth-first).
  void copy(InnerNode& node, int level, WaveletMap::Pool<InnerNode>& inner, WaveletMap::Pool<FineNode>& fine) {
    if (node.child_mask == 0) return;
    const int k = Popcount(node.child_mask);
    if (level == 2) {
      const uint32_t first = fine.allocate(k);
      for (int i = 0; i < k; ++i) fine.slots[first + static_cast<uint32_t>(i)] = m.fine_.slots[node.children + static_cast<uint32_t>(i)];
      node.children = first;
      return;
    }
    const uint32_t first = inner.allocate(k);
    for (int i = 0; i < k; ++i) inner.slots[first + static_cast<uint32_t>(i)] = m.inner_.slots[node.children + static_cast<uint32_t>(i)];
    node.children = first;
    for (int i = 0; i < k; ++i) {
      InnerNode child = inner.slots[first + static_cast<uint32_t>(i)];
      copy(child, level - 1, inner, fine);
      inner.slots[first + static_cast<uint32_t>(i)] = child;
    }
  }
};

int64_t WaveletMap::prune() {
  MapMaintenance w{*this};
  w.prune(root_, root_level_);
  return w.removed;
}

Expected<CompressStats> WaveletMap::compress(float threshold) {
  if (!std::isfinite(threshold) || threshold < 0.0f)
    return MakeError(ErrorKind::kInvalidArgument, "threshold must be finite and >= 0");
  CompressStats stats;
  MapMaintenance w{*this};
  stats.max_error_bound = w.compress(root_, root_level_, threshold, 0.0, stats.details_dropped);
  stats.nodes_removed = prune();
  // Counts are unchanged (observed bits are not touched), so nothing to recount.
  return stats;
}

void WaveletMap::compact() {
  Pool<InnerNode> inner;
  Pool<FineNode> fine;
  inner.slots.reserve(inner_.live);
  fine.slots.reserve(fine_.live);
  MapMaintenance w{*this};
  w.copy(root_, root_level_, inner, fine);
  inner_ = std::move(inner);
  fine_ = std::move(fine);
}

size_t WaveletMap::nodeCount() const { return 1 + inner_.live + fine_.live; }

std::vector<size_t> WaveletMap::nodeCountsByLevel() const {
  std::vector<size_t> counts(static_cast<size_t>(root_level_) + 1, 0);
  counts[static_cast<size_t>(root_level_)] = 1;
  struct Walk {
    const WaveletMap& m;
    std::vector<size_t>& counts;
    void visit(const InnerNode& n, int level) {
      const int k = Popcount(n.child_mask);
      counts[static_cast<size_t>(level - 1)] += static_cast<size_t>(k);
      if (level == 2) return;
      for (int i = 0; i < k; ++i) visit(m.inner_.slots[n.children + static_cast<uint32_t>(i)], level - 1);
    }
  };
  Walk{*this, counts}.visit(root_, root_level_);
  return counts;
}

size_t WaveletMap::bytesUsed() const { return sizeof(*this) + inner_.bytes() + fine_.bytes(); }

size_t WaveletMap::compactedBytes() const {
  return sizeof(*this) + inner_.live * sizeof(InnerNode) + fine_.live * sizeof(FineNode);
}

}  // namespace tessera
