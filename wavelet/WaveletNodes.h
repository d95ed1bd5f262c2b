#pragma once
// The wavelet tree's node layout, shared by the map, its update recursion, its reads and
// its file codec (internal to the wavelet library): the node pools, child groups and the
// canonical pruned form. Node types and their fields are documented in
// wavelet/WaveletMap.h.
#include <bit>
#include <cstdint>
#include <limits>

#include "core/Check.h"
#include "wavelet/HaarStep.h"
#include "wavelet/WaveletMap.h"

namespace tessera {

// --- Pools: groups of 1..4 slots, freed groups reused by size -------------------------

template <class Node>
uint32_t WaveletMap::Pool<Node>::allocate(int size) {
  TESSERA_CHECK(size >= 1 && size <= 4);
  live += static_cast<size_t>(size);
  auto& list = free[static_cast<size_t>(size)];
  if (!list.empty()) {
    const uint32_t first = list.back();
    list.pop_back();
    return first;
  }
  TESSERA_CHECK(slots.size() + static_cast<size_t>(size) < std::numeric_limits<uint32_t>::max());
  const auto first = static_cast<uint32_t>(slots.size());
  const size_t needed = slots.size() + static_cast<size_t>(size);
  // A quarter more, not the vector's doubling: a compacted pool (no reserve) that grew
  // by doubling would hold up to twice its nodes again at once, so compacting a map
  // that keeps growing (the gateway's) would save nothing. Still amortised O(1).
  if (needed > slots.capacity()) slots.reserve(needed + needed / 4);
  slots.resize(needed);
  return first;
}

template <class Node>
void WaveletMap::Pool<Node>::release(uint32_t first, int size) {
  TESSERA_CHECK(size >= 1 && size <= 4 && live >= static_cast<size_t>(size));
  live -= static_cast<size_t>(size);
  free[static_cast<size_t>(size)].push_back(first);
}

template <class Node>
size_t WaveletMap::Pool<Node>::bytes() const {
  size_t b = slots.capacity() * sizeof(Node);
  for (const auto& l : free) b += l.capacity() * sizeof(uint32_t);
  return b;
}

namespace wavelet_detail {

using InnerNode = WaveletMap::InnerNode;
using FineNode = WaveletMap::FineNode;

// Index of child q within its group (the present children before it).
inline int Rank(uint8_t mask, int q) { return std::popcount(static_cast<unsigned>(mask & ((1u << q) - 1u))); }
inline int Popcount(unsigned v) { return std::popcount(v); }
inline uint64_t CellsAt(int level) { return uint64_t{1} << (2 * level); }

// --- The canonical pruned form ---------------------------------------------------------

inline bool PrunableFine(const FineNode& f, unsigned nibble) {
  return haar::IsZero(f.d) && (nibble == 0 || nibble == 0xF);
}
inline uint16_t AllObservedBits(int level) { return level == 2 ? 0xFFFF : 0xF; }
inline bool PrunableInner(const InnerNode& n, int level) {
  return n.child_mask == 0 && haar::IsZero(n.d) && (n.observed == 0 || n.observed == AllObservedBits(level));
}
// A node standing for a uniform block (all details 0, no children).
inline InnerNode UniformInner(int level, bool observed) {
  InnerNode n;
  n.observed = observed ? AllObservedBits(level) : 0;
  n.observed_count = (observed && level <= 15) ? static_cast<uint32_t>(CellsAt(level)) : 0;
  return n;
}

// --- Child groups ----------------------------------------------------------------------

// Loads the children of `node` into kids[0..3] (present ones only).
template <class Node, class PoolT>
void LoadGroup(const PoolT& pool, const InnerNode& node, Node kids[4]) {
  int k = 0;
  for (int q = 0; q < 4; ++q)
    if (node.child_mask & (1u << q)) kids[q] = pool.slots[node.children + static_cast<uint32_t>(k++)];
}

// Writes kids back, reallocating the group when the set of present children changed.
template <class Node, class PoolT>
void StoreGroup(PoolT& pool, InnerNode& node, uint8_t new_mask, const Node kids[4]) {
  const uint8_t old_mask = node.child_mask;
  if (old_mask != new_mask) {
    if (old_mask != 0) pool.release(node.children, Popcount(old_mask));
    node.children = new_mask != 0 ? pool.allocate(Popcount(new_mask)) : 0;
    node.child_mask = new_mask;
  }
  int k = 0;
  for (int q = 0; q < 4; ++q)
    if (new_mask & (1u << q)) pool.slots[node.children + static_cast<uint32_t>(k++)] = kids[q];
}

// Observed cells below a node of level 3..15 from its children (counts above level 15
// would not fit and are computed on demand).
inline void RecountInner(InnerNode& node, int level, const InnerNode kids[4]) {
  if (level > 15) return;
  uint64_t c = 0;
  for (int q = 0; q < 4; ++q) {
    if (node.child_mask & (1u << q)) c += kids[q].observed_count;
    else if (node.observed & (1u << q)) c += CellsAt(level - 1);
  }
  node.observed_count = static_cast<uint32_t>(c);
}

}  // namespace wavelet_detail
}  // namespace tessera
