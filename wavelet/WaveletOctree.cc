#include "wavelet/WaveletOctree.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/Check.h"
#include "wavelet/Morton3.h"
#include "wavelet/OctreeHaarStep.h"
#include "wavelet/WaveletOctreeNodes.h"
#include "wavelet/WaveletOctreeUpdater.h"

namespace tessera {

using namespace octree_detail;

Status WaveletOctreeOptions::validate() const {
  if (!std::isfinite(voxel_m) || !(voxel_m >= 1e-4) || voxel_m > 1e3)
    return MakeError(ErrorKind::kInvalidArgument, "voxel_m must be in [0.0001, 1000] m");
  if (max_root_level < WaveletOctree::kMinRootLevel || max_root_level > WaveletOctree::kMaxRootLevel)
    return MakeError(ErrorKind::kInvalidArgument, "max_root_level must be in [" + std::to_string(WaveletOctree::kMinRootLevel) +
                                                      ", " + std::to_string(WaveletOctree::kMaxRootLevel) + "]");
  if (!std::isfinite(clamp_log_odds) || !(clamp_log_odds > 0.0f) || clamp_log_odds > 1e6f)
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be in (0, 1e6]");
  return OkStatus();
}

namespace {

std::string BoxText(const VoxelBox& b) {
  return "[" + std::to_string(b.min_x) + ", " + std::to_string(b.max_x) + ") x [" + std::to_string(b.min_y) + ", " +
         std::to_string(b.max_y) + ") x [" + std::to_string(b.min_z) + ", " + std::to_string(b.max_z) + ")";
}

// Whether the block of `level` at (bx, by, bz) and the box share a voxel.
bool Meets(const VoxelBox& b, int level, int64_t bx, int64_t by, int64_t bz) {
  const int64_t n = int64_t{1} << level;
  return bx < b.max_x && bx + n > b.min_x && by < b.max_y && by + n > b.min_y && bz < b.max_z && bz + n > b.min_z;
}
bool Inside(const VoxelBox& b, int level, int64_t bx, int64_t by, int64_t bz) {
  const int64_t n = int64_t{1} << level;
  return bx >= b.min_x && bx + n <= b.max_x && by >= b.min_y && by + n <= b.max_y && bz >= b.min_z && bz + n <= b.max_z;
}

// One delta on every voxel of a box: blocks wholly inside take it whole.
struct BoxPolicy {
  VoxelBox box;
  double delta;
  bool clamped;
  double clamp;

  Action classify(int level, int64_t bx, int64_t by, int64_t bz, bool uniform, double value) const {
    if (!Meets(box, level, bx, by, bz))
      return clamped ? KeepOrSnap(uniform, value, clamp, kAtClampRelTolerance * clamp) : Action{};
    if (!Inside(box, level, bx, by, bz)) return {Action::kRecurse, 0.0};
    if (!clamped) return {Action::kShift, delta};
    // The clamp is not linear: only a uniform block can take it whole.
    if (uniform) {
      const double v = SnapToClamp(value, clamp, kAtClampRelTolerance * clamp);
      return {Action::kSetUniform, std::clamp(v + delta, -clamp, clamp), true};
    }
    return {Action::kRecurse, 0.0};
  }
  bool voxel(int64_t x, int64_t y, int64_t z, double& v) const {
    if (clamped) v = SnapToClamp(v, clamp, kAtClampRelTolerance * clamp);
    if (!box.contains({x, y, z})) return false;
    v = clamped ? std::clamp(v + delta, -clamp, clamp) : v + delta;
    return true;
  }
};

// A dense patch. A summed-volume table of "delta != 0" lets blocks with nothing to add
// be skipped in O(1).
struct PatchPolicy {
  VoxelBox box;
  const float* deltas;
  int64_t w, h, d;
  bool clamped;
  double clamp;
  std::vector<uint32_t> sat;  // (w + 1) x (h + 1) x (d + 1)

  PatchPolicy(const VoxelBox& b, const float* values, bool c, double limit)
      : box(b), deltas(values), w(b.max_x - b.min_x), h(b.max_y - b.min_y), d(b.max_z - b.min_z), clamped(c),
        clamp(limit) {
    sat.assign(static_cast<size_t>((w + 1) * (h + 1) * (d + 1)), 0u);
    for (int64_t z = 0; z < d; ++z)
      for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x) {
          const uint32_t here = values[(z * h + y) * w + x] != 0.0f ? 1u : 0u;
          at(x + 1, y + 1, z + 1) = here + at(x, y + 1, z + 1) + at(x + 1, y, z + 1) + at(x + 1, y + 1, z) -
                                    at(x, y, z + 1) - at(x, y + 1, z) - at(x + 1, y, z) + at(x, y, z);
        }
  }
  uint32_t& at(int64_t x, int64_t y, int64_t z) { return sat[static_cast<size_t>((z * (h + 1) + y) * (w + 1) + x)]; }
  uint32_t at(int64_t x, int64_t y, int64_t z) const {
    return sat[static_cast<size_t>((z * (h + 1) + y) * (w + 1) + x)];
  }

  Action classify(int level, int64_t bx, int64_t by, int64_t bz, bool uniform, double value) const {
    const Action keep = clamped ? KeepOrSnap(uniform, value, clamp, kAtClampRelTolerance * clamp) : Action{};
    const int64_t n = int64_t{1} << level;
    const int64_t x0 = std::max(bx, box.min_x) - box.min_x, x1 = std::min(bx + n, box.max_x) - box.min_x;
    const int64_t y0 = std::max(by, box.min_y) - box.min_y, y1 = std::min(by + n, box.max_y) - box.min_y;
    const int64_t z0 = std::max(bz, box.min_z) - box.min_z, z1 = std::min(bz + n, box.max_z) - box.min_z;
    if (x0 >= x1 || y0 >= y1 || z0 >= z1) return keep;
    const uint32_t count = at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0) + at(x0, y0, z1) +
                           at(x0, y1, z0) + at(x1, y0, z0) - at(x0, y0, z0);
    return count == 0 ? keep : Action{Action::kRecurse, 0.0};
  }
  bool voxel(int64_t x, int64_t y, int64_t z, double& v) const {
    if (clamped) v = SnapToClamp(v, clamp, kAtClampRelTolerance * clamp);
    if (!box.contains({x, y, z})) return false;
    const float u = deltas[((z - box.min_z) * h + (y - box.min_y)) * w + (x - box.min_x)];
    if (u == 0.0f) return false;
    v = clamped ? std::clamp(v + u, -clamp, clamp) : v + u;
    return true;
  }
};

// Scattered voxel deltas, sorted by Morton code (relative to the root's first voxel):
// a block holds deltas iff its code range holds some, found by binary search.
struct BatchPolicy {
  struct Entry {
    uint64_t code;
    float delta;
  };
  std::vector<Entry> entries;  // by code, then given order
  VoxelBox root;
  bool clamped;
  double clamp;

  uint64_t code(int64_t x, int64_t y, int64_t z) const {
    return Morton3(static_cast<uint64_t>(x - root.min_x), static_cast<uint64_t>(y - root.min_y),
                  static_cast<uint64_t>(z - root.min_z));
  }
  const Entry* first(uint64_t c) const {
    return std::lower_bound(entries.data(), entries.data() + entries.size(), c,
                            [](const Entry& e, uint64_t v) { return e.code < v; });
  }
  Action classify(int level, int64_t bx, int64_t by, int64_t bz, bool uniform, double value) const {
    const uint64_t c0 = code(bx, by, bz);
    const Entry* e = first(c0);
    if (e != entries.data() + entries.size() && e->code < c0 + (uint64_t{1} << (3 * level))) return {Action::kRecurse, 0.0};
    return clamped ? KeepOrSnap(uniform, value, clamp, kAtClampRelTolerance * clamp) : Action{};
  }
  bool voxel(int64_t x, int64_t y, int64_t z, double& v) const {
    if (clamped) v = SnapToClamp(v, clamp, kAtClampRelTolerance * clamp);
    const uint64_t c = code(x, y, z);
    bool observed = false;
    for (const Entry* e = first(c); e != entries.data() + entries.size() && e->code == c; ++e) {
      v = clamped ? std::clamp(v + e->delta, -clamp, clamp) : v + e->delta;
      observed = true;
    }
    return observed;
  }
};

}  // namespace

// =======================================================================================
// Construction, growth, updates

WaveletOctree::WaveletOctree(WaveletOctreeOptions options) : options_(options) {
  TESSERA_CHECK(options.validate().ok());
}

VoxelBox WaveletOctree::rootBox() const {
  const int64_t h = int64_t{1} << (root_level_ - 1);
  return {-h, -h, -h, h, h, h};
}

Status WaveletOctree::checkExtent(const VoxelBox& b) const {
  const int64_t limit = int64_t{1} << (options_.max_root_level - 1);
  if (b.min_x < -limit || b.min_y < -limit || b.min_z < -limit || b.max_x > limit || b.max_y > limit || b.max_z > limit)
    return MakeError(ErrorKind::kOutOfRange, "voxels " + BoxText(b) + " lie beyond the largest octree (|index| <= 2^" +
                                                 std::to_string(options_.max_root_level - 1) + ", max_root_level " +
                                                 std::to_string(options_.max_root_level) + ")");
  return OkStatus();
}

void WaveletOctree::ensureCovers(const VoxelBox& b) {
  TESSERA_CHECK(checkExtent(b).ok());
  for (;;) {
    const VoxelBox r = rootBox();
    if (b.min_x >= r.min_x && b.min_y >= r.min_y && b.min_z >= r.min_z && b.max_x <= r.max_x && b.max_y <= r.max_y &&
        b.max_z <= r.max_z)
      return;
    grow();
  }
}

void WaveletOctree::grow() {
  const int L = root_level_;
  TESSERA_CHECK(L < options_.max_root_level);
  double cs[8];
  haar3::Inverse(root_scaling_, root_.d, cs);
  InnerNode fresh[8];
  double fresh_s[8];
  uint8_t root_mask = 0;
  for (int q = 0; q < 8; ++q) {
    // The old child q sits in the corner of the new child q that faces the origin.
    const int sub = 7 - q;
    InnerNode& n = fresh[q];
    double c[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    c[sub] = cs[q];
    double d[7];
    haar3::Forward(c, fresh_s[q], d);
    for (int k = 0; k < 7; ++k) n.d[k] = static_cast<float>(d[k]);
    uint64_t count = 0;
    if (root_.child_mask & (1u << q)) {
      const uint32_t old_index = ChildIndex(root_, q);
      if (L == 2) {
        const FineNode old = fine_.slots[old_index];
        n.children = fine_.allocate(1);
        fine_.slots[n.children] = old;
        count = static_cast<uint64_t>(Popcount(old.observed));
      } else {
        const InnerNode old = inner_.slots[old_index];
        n.children = inner_.allocate(1);
        inner_.slots[n.children] = old;
        count = old.observed_count;
      }
      n.child_mask = static_cast<uint8_t>(1u << sub);
    } else if (root_.observed & (1u << q)) {
      n.observed = static_cast<uint8_t>(1u << sub);
      count = VoxelsAt(L - 1);
    }
    n.observed_count = L <= kMaxCountedLevel ? static_cast<uint32_t>(count) : 0;
    if (!PrunableInner(n)) root_mask |= static_cast<uint8_t>(1u << q);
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
    for (int q = 0; q < 8; ++q)
      if (root_mask & (1u << q)) inner_.slots[root.children + static_cast<uint32_t>(k++)] = fresh[q];
  }
  // A pruned fresh child holds seven unknown octants, so it is wholly unknown.
  root.observed = 0;
  double s, d[7];
  haar3::Forward(fresh_s, s, d);
  for (int k = 0; k < 7; ++k) root.d[k] = static_cast<float>(d[k]);
  if (L + 1 <= kMaxCountedLevel) {
    uint64_t c = 0;
    for (int q = 0; q < 8; ++q) c += fresh[q].observed_count;
    root.observed_count = static_cast<uint32_t>(c);
  }
  root_ = root;
  root_level_ = L + 1;
  root_scaling_ = static_cast<float>(s);
}

template <class P>
void WaveletOctree::apply(P& policy) {
  WaveletOctreeUpdater<P>{*this, policy}.run();
}

Status WaveletOctree::addDelta(const VoxelKey& v, float delta, UpdateRule rule) {
  if (!std::isfinite(delta)) return MakeError(ErrorKind::kInvalidArgument, "delta is not finite");
  if (delta == 0.0f) return OkStatus();
  const int64_t limit = int64_t{1} << (options_.max_root_level - 1);
  if (v.x < -limit || v.x >= limit || v.y < -limit || v.y >= limit || v.z < -limit || v.z >= limit)
    return MakeError(ErrorKind::kOutOfRange, "voxel (" + std::to_string(v.x) + ", " + std::to_string(v.y) + ", " +
                                                 std::to_string(v.z) + ") lies beyond the largest octree (|index| <= 2^" +
                                                 std::to_string(options_.max_root_level - 1) + ")");
  return addBox({v.x, v.y, v.z, v.x + 1, v.y + 1, v.z + 1}, delta, rule);
}

Status WaveletOctree::addBlock(const BlockKey& b, float delta, UpdateRule rule) {
  if (b.level < 0 || b.level >= options_.max_root_level)
    return MakeError(ErrorKind::kInvalidArgument, "block level must be in [0, " +
                                                      std::to_string(options_.max_root_level - 1) + "]");
  // Checked before box() multiplies, so a hostile index cannot overflow.
  const int64_t n = (int64_t{1} << (options_.max_root_level - 1)) >> b.level;
  if (b.x < -n || b.x >= n || b.y < -n || b.y >= n || b.z < -n || b.z >= n)
    return MakeError(ErrorKind::kOutOfRange, "block (" + std::to_string(b.x) + ", " + std::to_string(b.y) + ", " +
                                                 std::to_string(b.z) + ") of level " + std::to_string(b.level) +
                                                 " lies beyond the largest octree");
  return addBox(b.box(), delta, rule);
}

Status WaveletOctree::addBox(const VoxelBox& box, float delta, UpdateRule rule) {
  if (!std::isfinite(delta)) return MakeError(ErrorKind::kInvalidArgument, "delta is not finite");
  if (box.empty()) return MakeError(ErrorKind::kInvalidArgument, "box " + BoxText(box) + " is empty");
  if (auto s = checkExtent(box); !s) return s;
  if (delta == 0.0f) return OkStatus();
  ensureCovers(box);
  BoxPolicy p{box, delta, rule == UpdateRule::kAddClamped, options_.clamp_log_odds};
  apply(p);
  return OkStatus();
}

Status WaveletOctree::addDeltas(std::span<const VoxelDelta> deltas, UpdateRule rule) {
  if (deltas.size() > kMaxBatchDeltas)
    return MakeError(ErrorKind::kOutOfRange, std::to_string(deltas.size()) + " deltas in one batch, more than " +
                                                 std::to_string(kMaxBatchDeltas));
  VoxelBox bounds;
  bool any = false;
  for (size_t i = 0; i < deltas.size(); ++i) {
    const VoxelDelta& d = deltas[i];
    if (!std::isfinite(d.delta))
      return MakeError(ErrorKind::kInvalidArgument, "delta " + std::to_string(i) + " is not finite");
    if (d.delta == 0.0f) continue;
    // Each voxel's own check first, so the box below cannot overflow.
    const int64_t limit = int64_t{1} << (options_.max_root_level - 1);
    const VoxelKey& v = d.voxel;
    if (v.x < -limit || v.x >= limit || v.y < -limit || v.y >= limit || v.z < -limit || v.z >= limit)
      return MakeError(ErrorKind::kOutOfRange, "delta " + std::to_string(i) + ": voxel (" + std::to_string(v.x) + ", " +
                                                   std::to_string(v.y) + ", " + std::to_string(v.z) +
                                                   ") lies beyond the largest octree");
    const VoxelBox one{v.x, v.y, v.z, v.x + 1, v.y + 1, v.z + 1};
    bounds = any ? VoxelBox{std::min(bounds.min_x, one.min_x), std::min(bounds.min_y, one.min_y),
                            std::min(bounds.min_z, one.min_z), std::max(bounds.max_x, one.max_x),
                            std::max(bounds.max_y, one.max_y), std::max(bounds.max_z, one.max_z)}
                 : one;
    any = true;
  }
  if (!any) return OkStatus();
  ensureCovers(bounds);
  BatchPolicy p{{}, rootBox(), rule == UpdateRule::kAddClamped, options_.clamp_log_odds};
  p.entries.reserve(deltas.size());
  for (const VoxelDelta& d : deltas)
    if (d.delta != 0.0f) p.entries.push_back({p.code(d.voxel.x, d.voxel.y, d.voxel.z), d.delta});
  // Stable: deltas for one voxel keep their order (the clamp does not commute).
  std::stable_sort(p.entries.begin(), p.entries.end(),
                   [](const BatchPolicy::Entry& a, const BatchPolicy::Entry& b) { return a.code < b.code; });
  apply(p);
  return OkStatus();
}

Status WaveletOctree::addPatch(const VoxelBox& box, std::span<const float> deltas, UpdateRule rule) {
  if (box.empty()) return MakeError(ErrorKind::kInvalidArgument, "patch box " + BoxText(box) + " is empty");
  if (auto s = checkExtent(box); !s) return s;
  // Within the octree's extent, so these products cannot overflow.
  const int64_t w = box.max_x - box.min_x, h = box.max_y - box.min_y, d = box.max_z - box.min_z;
  if (w > kMaxPatchVoxels || h > kMaxPatchVoxels || d > kMaxPatchVoxels || w * h > kMaxPatchVoxels ||
      w * h * d > kMaxPatchVoxels)
    return MakeError(ErrorKind::kOutOfRange, "patch " + BoxText(box) + " holds more than " +
                                                 std::to_string(kMaxPatchVoxels) + " voxels");
  if (static_cast<int64_t>(deltas.size()) != w * h * d)
    return MakeError(ErrorKind::kInvalidArgument, "patch " + BoxText(box) + " needs " + std::to_string(w * h * d) +
                                                      " deltas, got " + std::to_string(deltas.size()));
  for (size_t i = 0; i < deltas.size(); ++i)
    if (!std::isfinite(deltas[i]))
      return MakeError(ErrorKind::kInvalidArgument, "patch delta " + std::to_string(i) + " is not finite");
  // Checked before growing: a refused update changes nothing.
  ensureCovers(box);
  PatchPolicy p(box, deltas.data(), rule == UpdateRule::kAddClamped, options_.clamp_log_odds);
  apply(p);
  return OkStatus();
}

// =======================================================================================
// Reads and tree walks

// The read-only and rewriting walks over the tree: counts, block reads, iteration,
// prune, compact.
struct OctreeWalks {
  const WaveletOctree& m;

  // Observed voxels below child q of a node of `level`.
  uint64_t childCount(const InnerNode& n, int level, int q) const {
    if (!(n.child_mask & (1u << q))) return (n.observed & (1u << q)) ? VoxelsAt(level - 1) : 0;
    const uint32_t idx = ChildIndex(n, q);
    if (level == 2) return static_cast<uint64_t>(Popcount(m.fine_.slots[idx].observed));
    return count(m.inner_.slots[idx], level - 1);
  }
  uint64_t count(const InnerNode& n, int level) const {
    if (level <= kMaxCountedLevel) return n.observed_count;
    uint64_t c = 0;
    for (int q = 0; q < 8; ++q) c += childCount(n, level, q);
    return c;
  }

  void observed(const InnerNode& n, int level, int64_t bx, int64_t by, int64_t bz, double s, const VoxelBox& region,
                const std::function<void(const ObservedBlock&)>& visit) const {
    double cs[8];
    haar3::Inverse(s, n.d, cs);
    const int cl = level - 1;
    const int64_t half = int64_t{1} << cl;
    for (int q = 0; q < 8; ++q) {
      const int64_t cbx = bx + half * OffX(q), cby = by + half * OffY(q), cbz = bz + half * OffZ(q);
      if (!Meets(region, cl, cbx, cby, cbz)) continue;
      if (!(n.child_mask & (1u << q))) {
        if (n.observed & (1u << q)) visit({BlockKey{cl, cbx >> cl, cby >> cl, cbz >> cl}, static_cast<float>(cs[q])});
        continue;
      }
      const uint32_t idx = ChildIndex(n, q);
      if (level > 2) {
        observed(m.inner_.slots[idx], cl, cbx, cby, cbz, cs[q], region, visit);
        continue;
      }
      const FineNode& f = m.fine_.slots[idx];
      double c[8];
      haar3::Inverse(cs[q], f.d, c);
      for (int j = 0; j < 8; ++j) {
        const VoxelKey v{cbx + OffX(j), cby + OffY(j), cbz + OffZ(j)};
        if ((f.observed & (1u << j)) && region.contains(v)) visit({BlockKey{0, v.x, v.y, v.z}, static_cast<float>(c[j])});
      }
    }
  }

  void levels(const InnerNode& n, int level, std::vector<size_t>& counts) const {
    const int k = Popcount(n.child_mask);
    counts[static_cast<size_t>(level - 1)] += static_cast<size_t>(k);
    if (level == 2) return;
    for (int i = 0; i < k; ++i) levels(m.inner_.slots[n.children + static_cast<uint32_t>(i)], level - 1, counts);
  }
};

// The walks that rewrite nodes.
struct OctreeRewrites {
  WaveletOctree::Pool<InnerNode>& inner;
  WaveletOctree::Pool<FineNode>& fine;
  int64_t removed = 0;

  void prune(InnerNode& node, int level) {
    if (level == 2) {
      FineNode kids[8];
      LoadGroup(fine, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 8; ++q)
        if ((mask & (1u << q)) && PrunableFine(kids[q])) {
          mask &= static_cast<uint8_t>(~(1u << q));
          if (kids[q].observed != 0) node.observed |= static_cast<uint8_t>(1u << q);
          ++removed;
        }
      StoreGroup(fine, node, mask, kids);
      return;
    }
    InnerNode kids[8];
    LoadGroup(inner, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 8; ++q) {
      if (!(mask & (1u << q))) continue;
      prune(kids[q], level - 1);
      if (PrunableInner(kids[q])) {
        mask &= static_cast<uint8_t>(~(1u << q));
        if (kids[q].observed != 0) node.observed |= static_cast<uint8_t>(1u << q);
        ++removed;
      }
    }
    StoreGroup(inner, node, mask, kids);
  }
};

// Copies the subtree of `node` from (inner, fine) into fresh pools, depth-first.
template <class InnerPool, class FinePool>
void CopySubtree(InnerNode& node, int level, const InnerPool& from_inner, const FinePool& from_fine, InnerPool& to_inner,
                 FinePool& to_fine) {
  if (node.child_mask == 0) return;
  const int k = Popcount(node.child_mask);
  if (level == 2) {
    const uint32_t first = to_fine.allocate(k);
    for (int i = 0; i < k; ++i)
      to_fine.slots[first + static_cast<uint32_t>(i)] = from_fine.slots[node.children + static_cast<uint32_t>(i)];
    node.children = first;
    return;
  }
  const uint32_t first = to_inner.allocate(k);
  for (int i = 0; i < k; ++i)
    to_inner.slots[first + static_cast<uint32_t>(i)] = from_inner.slots[node.children + static_cast<uint32_t>(i)];
  node.children = first;
  for (int i = 0; i < k; ++i) {
    InnerNode child = to_inner.slots[first + static_cast<uint32_t>(i)];
    CopySubtree(child, level - 1, from_inner, from_fine, to_inner, to_fine);
    to_inner.slots[first + static_cast<uint32_t>(i)] = child;
  }
}

VoxelRead WaveletOctree::voxel(const VoxelKey& v) const {
  const VoxelBox r = rootBox();
  if (!r.contains(v)) return {};
  // Offsets from the root's first voxel: bit l - 1 picks the child at level l.
  const uint64_t ux = static_cast<uint64_t>(v.x - r.min_x), uy = static_cast<uint64_t>(v.y - r.min_y),
                 uz = static_cast<uint64_t>(v.z - r.min_z);
  auto child = [&](int level) {
    const int b = level - 1;
    return static_cast<int>(((ux >> b) & 1u) | (((uy >> b) & 1u) << 1) | (((uz >> b) & 1u) << 2));
  };
  double s = root_scaling_;
  const InnerNode* n = &root_;
  for (int level = root_level_;; --level) {
    const int q = child(level);
    s = haar3::ChildOf(s, n->d, q);
    if (!(n->child_mask & (1u << q))) {
      if (n->observed & (1u << q)) return {static_cast<float>(s), VoxelState::kObserved};
      return {};
    }
    const uint32_t idx = ChildIndex(*n, q);
    if (level == 2) {
      const FineNode& f = fine_.slots[idx];
      const int j = child(1);
      if (!(f.observed & (1u << j))) return {};
      return {static_cast<float>(haar3::ChildOf(s, f.d, j)), VoxelState::kObserved};
    }
    n = &inner_.slots[idx];
  }
}

Expected<BlockRead> WaveletOctree::block(const BlockKey& key) const {
  if (key.level < 0 || key.level > kMaxRootLevel)
    return MakeError(ErrorKind::kInvalidArgument, "block level must be in [0, " + std::to_string(kMaxRootLevel) + "]");
  BlockRead out;
  out.voxels = VoxelsAt(key.level);
  auto finish = [&](double mean, uint64_t observed) {
    out.mean_log_odds = static_cast<float>(mean);
    out.observed_voxels = observed;
    // Unknown voxels hold 0, so the observed voxels' sum is the whole block's.
    if (observed != 0)
      out.observed_mean_log_odds =
          static_cast<float>(mean * static_cast<double>(out.voxels) / static_cast<double>(observed));
    return out;
  };
  if (key.level == 0) {
    const VoxelRead v = voxel({key.x, key.y, key.z});
    return finish(v.log_odds, v.state == VoxelState::kObserved ? 1 : 0);
  }
  const int L = root_level_;
  const int64_t half = int64_t{1} << (L - 1);
  OctreeWalks walks{*this};
  if (key.level >= L) {
    // Each root child (aligned, level L - 1) lies inside exactly one block of this level.
    double cs[8];
    haar3::Inverse(root_scaling_, root_.d, cs);
    double sum = 0.0;
    uint64_t observed = 0;
    for (int q = 0; q < 8; ++q) {
      const int64_t cbx = -half + half * OffX(q), cby = -half + half * OffY(q), cbz = -half + half * OffZ(q);
      if ((cbx >> key.level) != key.x || (cby >> key.level) != key.y || (cbz >> key.level) != key.z) continue;
      sum += cs[q];
      observed += walks.childCount(root_, L, q);
    }
    return finish(std::ldexp(sum, -3 * (key.level - (L - 1))), observed);
  }
  // Checked before shifting, so a hostile index cannot overflow.
  const int64_t n = half >> key.level;
  if (key.x < -n || key.x >= n || key.y < -n || key.y >= n || key.z < -n || key.z >= n) return finish(0.0, 0);
  const uint64_t ux = static_cast<uint64_t>((key.x << key.level) + half),
                 uy = static_cast<uint64_t>((key.y << key.level) + half),
                 uz = static_cast<uint64_t>((key.z << key.level) + half);
  double s = root_scaling_;
  const InnerNode* node = &root_;
  for (int level = L;; --level) {
    const int b = level - 1;
    const int q = static_cast<int>(((ux >> b) & 1u) | (((uy >> b) & 1u) << 1) | (((uz >> b) & 1u) << 2));
    s = haar3::ChildOf(s, node->d, q);
    // A pruned child is uniform: the block holds its value and its observed state.
    if (!(node->child_mask & (1u << q))) return finish(s, (node->observed & (1u << q)) ? out.voxels : 0);
    if (level - 1 == key.level) return finish(s, walks.childCount(*node, level, q));
    node = &inner_.slots[ChildIndex(*node, q)];
  }
}

std::array<float, 7> WaveletOctree::details(const BlockKey& key) const {
  std::array<float, 7> out{};
  if (key.level < 1 || key.level >= root_level_) return out;
  const int64_t half = int64_t{1} << (root_level_ - 1);
  const int64_t n = half >> key.level;
  if (key.x < -n || key.x >= n || key.y < -n || key.y >= n || key.z < -n || key.z >= n) return out;
  const uint64_t ux = static_cast<uint64_t>((key.x << key.level) + half),
                 uy = static_cast<uint64_t>((key.y << key.level) + half),
                 uz = static_cast<uint64_t>((key.z << key.level) + half);
  const InnerNode* node = &root_;
  for (int level = root_level_; level > key.level; --level) {
    const int b = level - 1;
    const int q = static_cast<int>(((ux >> b) & 1u) | (((uy >> b) & 1u) << 1) | (((uz >> b) & 1u) << 2));
    if (!(node->child_mask & (1u << q))) return out;
    const uint32_t idx = ChildIndex(*node, q);
    if (level == 2) {
      std::copy(fine_.slots[idx].d, fine_.slots[idx].d + 7, out.begin());
      return out;
    }
    node = &inner_.slots[idx];
  }
  std::copy(node->d, node->d + 7, out.begin());
  return out;
}

int64_t WaveletOctree::observedCount() const {
  return static_cast<int64_t>(OctreeWalks{*this}.count(root_, root_level_));
}

void WaveletOctree::forEachObserved(const VoxelBox& region, const std::function<void(const ObservedBlock&)>& visit) const {
  if (region.empty()) return;
  const VoxelBox r = rootBox();
  OctreeWalks{*this}.observed(root_, root_level_, r.min_x, r.min_y, r.min_z, root_scaling_, region, visit);
}

void WaveletOctree::forEachObserved(const std::function<void(const ObservedBlock&)>& visit) const {
  forEachObserved(rootBox(), visit);
}

// =======================================================================================
// Maintenance and memory

int64_t WaveletOctree::prune() {
  OctreeRewrites w{inner_, fine_};
  w.prune(root_, root_level_);
  return w.removed;
}

void WaveletOctree::compact() {
  Pool<InnerNode> inner;
  Pool<FineNode> fine;
  inner.slots.reserve(inner_.live);
  fine.slots.reserve(fine_.live);
  CopySubtree(root_, root_level_, inner_, fine_, inner, fine);
  inner_ = std::move(inner);
  fine_ = std::move(fine);
}

size_t WaveletOctree::nodeCount() const { return 1 + inner_.live + fine_.live; }

std::vector<size_t> WaveletOctree::nodeCountsByLevel() const {
  std::vector<size_t> counts(static_cast<size_t>(root_level_) + 1, 0);
  counts[static_cast<size_t>(root_level_)] = 1;
  OctreeWalks{*this}.levels(root_, root_level_, counts);
  return counts;
}

size_t WaveletOctree::bytesUsed() const { return sizeof(*this) + inner_.bytes() + fine_.bytes(); }

size_t WaveletOctree::compactedBytes() const {
  return sizeof(*this) + inner_.live * sizeof(InnerNode) + fine_.live * sizeof(FineNode);
}

}  // namespace tessera
