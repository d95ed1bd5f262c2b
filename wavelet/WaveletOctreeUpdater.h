#pragma once
// The octree's update walk, shared by every update (boxes, blocks, dense patches) and
// meant for the hierarchical rasterizer of depth frames (internal to the wavelet
// library). It walks the tree from the root, asks a policy what to do with each child
// block, reconstructs the touched children's values in double, applies the update at
// the coarsest level that allows it, and transforms back; lossless pruning is kept on
// the way up. The quadtree's walk (wavelet/WaveletUpdater.h) in 3D.
//
// A policy provides
//   Action classify(int level, int64_t bx, int64_t by, int64_t bz, bool uniform, double value);
//     for the child block of `level` (>= 1) whose first voxel is (bx, by, bz); `uniform`
//     when the block is a pruned child (then `value` is its value everywhere), else
//     `value` is its mean;
//   bool voxel(int64_t x, int64_t y, int64_t z, double& v);
//     updates one voxel's value in place and says whether the voxel becomes observed.
#include <cmath>
#include <cstdint>

#include "core/Check.h"
#include "wavelet/OctreeHaarStep.h"
#include "wavelet/WaveletOctree.h"
#include "wavelet/WaveletOctreeNodes.h"

namespace tessera {
namespace octree_detail {

// Relative to the clamp: a value this close to a clamp bound counts as at the bound and
// clamped updates snap it onto the bound, as in the quadtree (wavelet/WaveletUpdater.h,
// where the figure is argued): stored coefficients carry float rounding, so an exactly
// saturated region reads the bound +- a few 1e-6 and would otherwise never be pruned.
constexpr double kAtClampRelTolerance = 2e-6;

inline double SnapToClamp(double v, double clamp, double tolerance) {
  if (std::abs(v + clamp) <= tolerance) return -clamp;
  if (std::abs(v - clamp) <= tolerance) return clamp;
  return v;
}

// What a policy does with one child block.
struct Action {
  enum Kind {
    kKeep,        // leave the block as it is
    kSetUniform,  // a pruned (uniform) block takes `value`
    kShift,       // add `value` to every voxel of the block: its scaling only
    kRecurse,     // visit its children
  } kind = kKeep;
  double value = 0.0;
  bool observe = true;  // kSetUniform: the block becomes wholly observed (false: a snap)
};

// A uniform block that a clamped update leaves alone is still snapped onto the bound.
inline Action KeepOrSnap(bool uniform, double value, double clamp, double tolerance) {
  if (!uniform) return {};
  const double snapped = SnapToClamp(value, clamp, tolerance);
  return snapped == value ? Action{} : Action{Action::kSetUniform, snapped, false};
}

// Child q's offset along x, y, z (0 or 1).
inline int OffX(int q) { return q & 1; }
inline int OffY(int q) { return (q >> 1) & 1; }
inline int OffZ(int q) { return (q >> 2) & 1; }

}  // namespace octree_detail

template <class P>
struct WaveletOctreeUpdater {
  using Action = octree_detail::Action;
  using InnerNode = WaveletOctree::InnerNode;
  using FineNode = WaveletOctree::FineNode;

  WaveletOctree& m;
  P& policy;
  struct Result {
    double s;
    bool changed;
  };

  void run() {
    const int L = m.root_level_;
    const int64_t o = -(int64_t{1} << (L - 1));
    const Result r = inner(m.root_, L, o, o, o, m.root_scaling_);
    if (r.changed) m.root_scaling_ = static_cast<float>(r.s);
  }

  // Marks every voxel of a present node's block observed (a kShift onto a stored
  // subtree): costs the subtree's nodes, nothing where it is already wholly observed.
  void markObserved(InnerNode& node, int level) {
    using namespace octree_detail;
    if (level <= kMaxCountedLevel && node.observed_count == VoxelsAt(level)) return;
    if (level == 2) {
      FineNode kids[8];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 8; ++q) {
        if (!(mask & (1u << q))) continue;
        kids[q].observed = 0xFF;
        if (PrunableFine(kids[q])) mask &= static_cast<uint8_t>(~(1u << q));
      }
      StoreGroup(m.fine_, node, mask, kids);
      node.observed = static_cast<uint8_t>(~mask);
      RecountFromFine(node, kids);
      return;
    }
    InnerNode kids[8];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 8; ++q) {
      if (!(mask & (1u << q))) continue;
      markObserved(kids[q], level - 1);
      if (PrunableInner(kids[q])) mask &= static_cast<uint8_t>(~(1u << q));
    }
    StoreGroup(m.inner_, node, mask, kids);
    node.observed = static_cast<uint8_t>(~mask);
    RecountFromInner(node, level, kids);
  }

  Result fine(FineNode& node, int64_t bx, int64_t by, int64_t bz, double s) {
    using namespace octree_detail;
    double c[8];
    haar3::Inverse(s, node.d, c);
    bool changed = false;
    for (int q = 0; q < 8; ++q) {
      double v = c[q];
      if (policy.voxel(bx + OffX(q), by + OffY(q), bz + OffZ(q), v)) node.observed |= static_cast<uint8_t>(1u << q);
      if (v != c[q]) {
        c[q] = v;
        changed = true;
      }
    }
    if (!changed) return {s, false};
    double s2, d[7];
    haar3::Forward(c, s2, d);
    for (int k = 0; k < 7; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }

  Result inner(InnerNode& node, int level, int64_t bx, int64_t by, int64_t bz, double s) {
    double cs[8];
    haar3::Inverse(s, node.d, cs);
    const bool changed = level == 2 ? fineChildren(node, bx, by, bz, cs) : innerChildren(node, level, bx, by, bz, cs);
    if (!changed) return {s, false};
    double s2, d[7];
    haar3::Forward(cs, s2, d);
    for (int k = 0; k < 7; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }

 private:
  // One child's outcome, common to both kinds of children: cs is its value (updated in
  // place), present/full its stored state; returns whether its value changed.
  template <class Kid, class Recurse, class Mark, class MakeUniform>
  bool visitChild(const Action& a, double& cs, bool& present, bool& full, Kid& kid, Recurse recurse, Mark mark,
                  MakeUniform make_uniform) {
    bool changed = false;
    switch (a.kind) {
      case Action::kKeep: break;
      case Action::kSetUniform:
        TESSERA_CHECK(!present);
        if (a.value != cs) changed = true;
        cs = a.value;
        if (a.observe) full = true;
        break;
      case Action::kShift:
        if (a.value != 0.0) changed = true;
        cs += a.value;
        if (present) mark(kid);
        else full = true;
        break;
      case Action::kRecurse: {
        if (!present) {
          kid = make_uniform(full);
          present = true;
        }
        const Result r = recurse(kid, cs);
        if (r.changed) {
          cs = r.s;
          changed = true;
        }
        break;
      }
    }
    return changed;
  }

  // The eight children of a level-2 node (level-1 nodes, whose children are voxels).
  bool fineChildren(InnerNode& node, int64_t bx, int64_t by, int64_t bz, double cs[8]) {
    using namespace octree_detail;
    bool changed = false;
    FineNode kids[8];
    LoadGroup(m.fine_, node, kids);
    uint8_t mask = node.child_mask, observed = node.observed;
    for (int q = 0; q < 8; ++q) {
      const int64_t cbx = bx + 2 * OffX(q), cby = by + 2 * OffY(q), cbz = bz + 2 * OffZ(q);
      bool present = mask & (1u << q);
      bool full = !present && (observed & (1u << q));
      const Action a = policy.classify(1, cbx, cby, cbz, !present, cs[q]);
      changed |= visitChild(
          a, cs[q], present, full, kids[q],
          [&](FineNode& k, double s) { return fine(k, cbx, cby, cbz, s); },
          [](FineNode& k) { k.observed = 0xFF; }, [](bool f) { return UniformFine(f); });
      if (present && PrunableFine(kids[q])) {
        present = false;
        full = kids[q].observed != 0;
      }
      if (present) full = false;
      mask = static_cast<uint8_t>(present ? (mask | (1u << q)) : (mask & ~(1u << q)));
      observed = static_cast<uint8_t>(full ? (observed | (1u << q)) : (observed & ~(1u << q)));
    }
    StoreGroup(m.fine_, node, mask, kids);
    node.observed = observed;
    RecountFromFine(node, kids);
    return changed;
  }

  // The eight children of a node of level >= 3 (nodes of level >= 2).
  bool innerChildren(InnerNode& node, int level, int64_t bx, int64_t by, int64_t bz, double cs[8]) {
    using namespace octree_detail;
    const int64_t half = int64_t{1} << (level - 1);
    const int cl = level - 1;
    bool changed = false;
    InnerNode kids[8];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask, observed = node.observed;
    for (int q = 0; q < 8; ++q) {
      const int64_t cbx = bx + half * OffX(q), cby = by + half * OffY(q), cbz = bz + half * OffZ(q);
      bool present = mask & (1u << q);
      bool full = !present && (observed & (1u << q));
      const Action a = policy.classify(cl, cbx, cby, cbz, !present, cs[q]);
      changed |= visitChild(
          a, cs[q], present, full, kids[q],
          [&](InnerNode& k, double s) { return inner(k, cl, cbx, cby, cbz, s); },
          [&](InnerNode& k) { markObserved(k, cl); }, [&](bool f) { return UniformInner(cl, f); });
      if (present && PrunableInner(kids[q])) {
        present = false;
        full = kids[q].observed != 0;
      }
      if (present) full = false;
      mask = static_cast<uint8_t>(present ? (mask | (1u << q)) : (mask & ~(1u << q)));
      observed = static_cast<uint8_t>(full ? (observed | (1u << q)) : (observed & ~(1u << q)));
    }
    StoreGroup(m.inner_, node, mask, kids);
    node.observed = observed;
    RecountFromInner(node, level, kids);
    return changed;
  }
};

}  // namespace tessera
