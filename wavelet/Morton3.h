#pragma once
// The 3D Morton code the octree sorts voxels by: the bits of (x, y, z) interleaved, x
// lowest, 21 bits an axis. 3 bits a level, so the digit at 3 (l - 1) is the child index
// q = qx + 2 qy + 4 qz at level l, and a node-aligned block of level l is one
// contiguous range of 8^l codes.
#include <cstdint>

namespace tessera {

// The low 21 bits of v, each moved to bit 3i.
constexpr uint64_t MortonSpread3(uint64_t v) {
  v &= 0x1FFFFF;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

constexpr uint64_t Morton3(uint64_t ux, uint64_t uy, uint64_t uz) {
  return MortonSpread3(ux) | MortonSpread3(uy) << 1 | MortonSpread3(uz) << 2;
}

static_assert(Morton3(1, 0, 0) == 1 && Morton3(0, 1, 0) == 2 && Morton3(0, 0, 1) == 4);
static_assert(Morton3(0x1FFFFF, 0x1FFFFF, 0x1FFFFF) == (uint64_t{1} << 63) - 1);

}  // namespace tessera
