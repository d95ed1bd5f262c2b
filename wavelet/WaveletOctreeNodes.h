#pragma once
// The wavelet octree's node layout, shared by the tree, its update walk, its reads and
// its file codec (internal to the wavelet library): the node pools, child groups and
// the canonical pruned form. Node types and their fields are documented in
// wavelet/WaveletOctree.h.
#include <bit>
#include <cstdint>
#include <limits>

#include "core/Check.h"
#include "wavelet/OctreeHaarStep.h"
#include "wavelet/WaveletOctree.h"

namespace tessera {

// --- Pools: groups of 1..8 slots, freed groups reused by size -------------------------

template <class Node>
uint32_t WaveletOctree::Pool<Node>::allocate(int size) {
  TESSERA_CHECK(size >= 1 && size <= 8);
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
  // A quarter more rather than doubling, as the quadtree's pools: a compacted pool that
  // grew by doubling would at once hold up to twice its nodes again.
  if (needed > slots.capacity()) slots.reserve(needed + needed / 4);
  slots.resize(needed);
  return first;
}

template <class Node>
void WaveletOctree::Pool<Node>::release(uint32_t first, int size) {
  TESSERA_CHECK(size >= 1 && size <= 8 && live >= static_cast<size_t>(size));
  live -= static_cast<size_t>(size);
  free[static_cast<size_t>(size)].push_back(first);
}

template <class Node>
size_t WaveletOctree::Pool<Node>::bytes() const {
  size_t b = slots.capacity() * sizeof(Node);
  for (const auto& l : free) b += l.capacity() * sizeof(uint32_t);
  return b;
}

namespace octree_detail {

using InnerNode = WaveletOctree::InnerNode;
using FineNode = WaveletOctree::FineNode;

// Observed counts are kept up to this level (8^10 = 2^30 fits the 32-bit field).
constexpr int kMaxCountedLevel = 10;

inline int Popcount(unsigned v) { return std::popcount(v); }
// Index of child q within its group (the present children before it).
inline int Rank(uint8_t mask, int q) { return Popcount(mask & ((1u << q) - 1u)); }
inline uint64_t VoxelsAt(int level) { return uint64_t{1} << (3 * level); }
inline uint32_t ChildIndex(const InnerNode& n, int q) { return n.children + static_cast<uint32_t>(Rank(n.child_mask, q)); }

// --- The canonical pruned form ---------------------------------------------------------

inline bool PrunableFine(const FineNode& f) { return haar3::IsZero(f.d) && (f.observed == 0 || f.observed == 0xFF); }
inline bool PrunableInner(const InnerNode& n) {
  return n.child_mask == 0 && haar3::IsZero(n.d) && (n.observed == 0 || n.observed == 0xFF);
}
// Nodes standing for a uniform block (all details 0, no children).
inline FineNode UniformFine(bool observed) {
  FineNode f;
  f.observed = observed ? 0xFF : 0;
  return f;
}
inline InnerNode UniformInner(int level, bool observed) {
  InnerNode n;
  n.observed = observed ? 0xFF : 0;
  n.observed_count = (observed && level <= kMaxCountedLevel) ? static_cast<uint32_t>(VoxelsAt(level)) : 0;
  return n;
}

// --- Child groups ----------------------------------------------------------------------

// Loads the present children of `node` into kids[0..7].
template <class Node, class PoolT>
void LoadGroup(const PoolT& pool, const InnerNode& node, Node kids[8]) {
  int k = 0;
  for (int q = 0; q < 8; ++q)
    if (node.child_mask & (1u << q)) kids[q] = pool.slots[node.children + static_cast<uint32_t>(k++)];
}

// Writes kids back, reallocating the group when the set of present children changed.
template <class Node, class PoolT>
void StoreGroup(PoolT& pool, InnerNode& node, uint8_t new_mask, const Node kids[8]) {
  const uint8_t old_mask = node.child_mask;
  if (old_mask != new_mask) {
    if (old_mask != 0) pool.release(node.children, Popcount(old_mask));
    node.children = new_mask != 0 ? pool.allocate(Popcount(new_mask)) : 0;
    node.child_mask = new_mask;
  }
  int k = 0;
  for (int q = 0; q < 8; ++q)
    if (new_mask & (1u << q)) pool.slots[node.children + static_cast<uint32_t>(k++)] = kids[q];
}

// Observed voxels below a node of level 2..10 from its children (level 2: level-1
// children, whose count is their popcount).
inline void RecountFromFine(InnerNode& node, const FineNode kids[8]) {
  uint64_t c = 0;
  for (int q = 0; q < 8; ++q) {
    if (node.child_mask & (1u << q)) c += static_cast<uint64_t>(Popcount(kids[q].observed));
    else if (node.observed & (1u << q)) c += 8;
  }
  node.observed_count = static_cast<uint32_t>(c);
}
inline void RecountFromInner(InnerNode& node, int level, const InnerNode kids[8]) {
  if (level > kMaxCountedLevel) return;
  uint64_t c = 0;
  for (int q = 0; q < 8; ++q) {
    if (node.child_mask & (1u << q)) c += kids[q].observed_count;
    else if (node.observed & (1u << q)) c += VoxelsAt(level - 1);
  }
  node.observed_count = static_cast<uint32_t>(c);
}

}  // namespace octree_detail
}  // namespace tessera
