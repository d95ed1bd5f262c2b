#pragma once
// The update recursion shared by dense patches (addPatch, fusePatch, addDelta) and the
// hierarchical rasterization (internal to the wavelet library). It walks the tree from
// the root, asks a policy what to do with each child block, reconstructs the touched
// children's values in double, applies the update at the finest level that is needed,
// and transforms back; lossless pruning is kept on the way up.
//
// A policy provides
//   Action classify(int level, int64_t bx, int64_t by, bool uniform, double value);
//     for the block of `level` whose first cell is (bx, by); `uniform` when the block is
//     a pruned child (then `value` is its value everywhere), else `value` is its mean;
//   bool cell(int64_t ix, int64_t iy, double& v);
//     updates one cell's value in place and says whether the cell becomes observed.
#include <cmath>
#include <cstdint>

#include "core/Check.h"
#include "wavelet/HaarStep.h"
#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletNodes.h"

namespace tessera {
namespace wavelet_detail {

// Relative to the clamp: a value this close to a clamp bound counts as at the bound
// (Algorithm 2's stop) and clamped updates snap it onto the bound (SnapToClamp).
// Stored coefficients carry float rounding (ulp(7) = 4.8e-7) that grows with depth, so
// an exactly clamped region reads -7 +- a few 1e-6; 2e-6 * 7 = 1.4e-5 covers it, and
// the tree then stays as small as the dense map's non-uniform blocks allow (figures in
// docs/wavelet.md, "Arithmetic, pruning, clamping"). It is the most a snap or a stop
// moves a value.
constexpr double kAtClampRelTolerance = 2e-6;

// Clamped updates snap a value within `tolerance` of a clamp bound to the bound, on
// every cell they visit, whether or not this update touches it: rounding noise (a few
// ulps) would otherwise keep exactly saturated neighbours apart and nothing would be
// pruned. Costs at most `tolerance` of error.
inline double SnapToClamp(double v, double clamp, double tolerance) {
  if (std::abs(v + clamp) <= tolerance) return -clamp;
  if (std::abs(v - clamp) <= tolerance) return clamp;
  return v;
}

// What a policy does with one child block.
struct Action {
  enum Kind { kKeep, kSetUniform, kShift, kRecurse } kind = kKeep;
  double value = 0.0;
  bool observe = true;  // kSetUniform: the block becomes wholly observed (false: a snap)
};

// A uniform block that a clamped update leaves alone is still snapped onto the bound.
inline Action KeepOrSnap(bool uniform, double value, double clamp, double tolerance) {
  if (!uniform) return {};
  const double snapped = SnapToClamp(value, clamp, tolerance);
  return snapped == value ? Action{} : Action{Action::kSetUniform, snapped, false};
}

}  // namespace wavelet_detail

template <class P>
struct WaveletUpdater {
  using Action = wavelet_detail::Action;
  using InnerNode = WaveletMap::InnerNode;
  using FineNode = WaveletMap::FineNode;

  WaveletMap& m;
  P& policy;
  struct Result {
    double s;
    bool changed;
  };

  void run() {
    const int L = m.root_level_;
    const int64_t o = -(int64_t{1} << (L - 1));
    const Result r = inner(m.root_, L, o, o, m.root_scaling_);
    if (r.changed) m.root_scaling_ = static_cast<float>(r.s);
  }

  // Marks every cell of a present node's block observed (Algorithm 1's uniform shift).
  void markObserved(InnerNode& node, int level) {
    using namespace wavelet_detail;
    if (level <= 15 && node.observed_count == CellsAt(level)) return;
    if (level == 2) {
      FineNode kids[4];
      LoadGroup(m.fine_, node, kids);
      uint8_t mask = node.child_mask;
      for (int q = 0; q < 4; ++q)
        if ((mask & (1u << q)) && haar::IsZero(kids[q].d)) mask &= static_cast<uint8_t>(~(1u << q));
      node.observed = 0xFFFF;
      StoreGroup(m.fine_, node, mask, kids);
      node.observed_count = 16;
      return;
    }
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      if (!(mask & (1u << q))) continue;
      markObserved(kids[q], level - 1);
      if (PrunableInner(kids[q], level - 1)) mask &= static_cast<uint8_t>(~(1u << q));
    }
    StoreGroup(m.inner_, node, mask, kids);
    node.observed = static_cast<uint16_t>(~mask & 0xF);
    RecountInner(node, level, kids);
  }

  Result fine(FineNode& node, int64_t bx, int64_t by, double s, unsigned& nibble) {
    double c[4];
    haar::Inverse(s, node.d, c);
    bool changed = false;
    for (int j = 0; j < 4; ++j) {
      double v = c[j];
      if (policy.cell(bx + (j & 1), by + (j >> 1), v)) nibble |= 1u << j;
      if (v != c[j]) {
        c[j] = v;
        changed = true;
      }
    }
    if (!changed) return {s, false};
    double s2, d[3];
    haar::Forward(c, s2, d);
    for (int k = 0; k < 3; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }

  Result inner(InnerNode& node, int level, int64_t bx, int64_t by, double s) {
    double cs[4];
    haar::Inverse(s, node.d, cs);
    const bool changed = level == 2 ? finestChildren(node, bx, by, cs) : innerChildren(node, level, bx, by, cs);
    if (!changed) return {s, false};
    double s2, d[3];
    haar::Forward(cs, s2, d);
    for (int k = 0; k < 3; ++k) node.d[k] = static_cast<float>(d[k]);
    return {s2, true};
  }

 private:
  // The four children of a level-2 node (finest nodes, observed bits in the parent).
  // cs: the children's values, updated in place; returns whether any changed.
  bool finestChildren(InnerNode& node, int64_t bx, int64_t by, double cs[4]) {
    using namespace wavelet_detail;
    const int64_t half = 2;
    bool changed = false;
    FineNode kids[4];
    LoadGroup(m.fine_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
      bool present = mask & (1u << q);
      unsigned nibble = (node.observed >> (4 * q)) & 0xFu;
      const Action a = policy.classify(1, cbx, cby, !present, cs[q]);
      switch (a.kind) {
        case Action::kKeep: break;
        case Action::kSetUniform:
          TESSERA_CHECK(!present);
          if (a.value != cs[q]) changed = true;
          cs[q] = a.value;
          if (a.observe) nibble = 0xF;
          break;
        case Action::kShift:
          cs[q] += a.value;
          changed = true;
          nibble = 0xF;
          break;
        case Action::kRecurse: {
          if (!present) {
            kids[q] = FineNode{};
            present = true;
          }
          const Result r = fine(kids[q], cbx, cby, cs[q], nibble);
          if (r.changed) {
            cs[q] = r.s;
            changed = true;
          }
          break;
        }
      }
      if (present && PrunableFine(kids[q], nibble)) present = false;
      mask = present ? (mask | (1u << q)) : (mask & ~(1u << q));
      node.observed = static_cast<uint16_t>((node.observed & ~(0xFu << (4 * q))) | (nibble << (4 * q)));
    }
    StoreGroup(m.fine_, node, mask, kids);
    node.observed_count = static_cast<uint32_t>(Popcount(node.observed));
    return changed;
  }

  // The four children of a node of level >= 3 (inner nodes).
  bool innerChildren(InnerNode& node, int level, int64_t bx, int64_t by, double cs[4]) {
    using namespace wavelet_detail;
    const int64_t half = int64_t{1} << (level - 1);
    const int cl = level - 1;
    bool changed = false;
    InnerNode kids[4];
    LoadGroup(m.inner_, node, kids);
    uint8_t mask = node.child_mask;
    for (int q = 0; q < 4; ++q) {
      const int64_t cbx = bx + (q & 1) * half, cby = by + (q >> 1) * half;
      bool present = mask & (1u << q);
      bool full = !present && (node.observed & (1u << q));
      const Action a = policy.classify(cl, cbx, cby, !present, cs[q]);
      switch (a.kind) {
        case Action::kKeep: break;
        case Action::kSetUniform:
          TESSERA_CHECK(!present);
          if (a.value != cs[q]) changed = true;
          cs[q] = a.value;
          if (a.observe) full = true;
          break;
        case Action::kShift:
          cs[q] += a.value;
          changed = true;
          if (present) markObserved(kids[q], cl);
          else full = true;
          break;
        case Action::kRecurse: {
          if (!present) {
            kids[q] = UniformInner(cl, full);
            present = true;
          }
          const Result r = inner(kids[q], cl, cbx, cby, cs[q]);
          if (r.changed) {
            cs[q] = r.s;
            changed = true;
          }
          break;
        }
      }
      if (present && PrunableInner(kids[q], cl)) {
        present = false;
        full = kids[q].observed != 0;
      }
      if (present) full = false;
      mask = present ? (mask | (1u << q)) : (mask & ~(1u << q));
      node.observed = static_cast<uint16_t>(full ? (node.observed | (1u << q)) : (node.observed & ~(1u << q)));
    }
    StoreGroup(m.inner_, node, mask, kids);
    RecountInner(node, level, kids);
    return changed;
  }
};

}  // namespace tessera
