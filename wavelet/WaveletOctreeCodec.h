#pragma once
// The wavelet octree's file format (WaveletOctree::serialize and Deserialize), all
// little-endian:
//   header   "TWVO", u32 version (1), f64 voxel size (m), u32 max root level, f32 clamp
//            (log-odds), u32 root level, f32 root scaling, u64 count of nodes of level
//            >= 2 (root included), u64 count of level-1 nodes;
//   nodes    depth-first from the root: a node of level >= 2 is u8 child mask, u8
//            observed bits, 7 x f32 details, then its present children in order 0..7
//            (those of a level-2 node are level-1 nodes: u8 observed bits, 7 x f32
//            details; above, nodes of level >= 2);
//   trailer  u32 CRC-32 (IEEE 802.3) of every byte before it.
// The loader accepts only the canonical pruned form that serialize() writes, so an
// accepted file serializes back to the same bytes. Before it allocates anything it
// checks the header (options, root level, finite and bounded values) and that the node
// counts account for the file's size exactly, so memory is bounded by the input's size
// and recursion by the root level (<= 21); then the tree structure, then the checksum
// (last, so a fuzzer still walks the parser). Malformed bytes give kParse /
// kInconsistent / kOutOfRange with a message naming the byte, never a crash. It does
// not check that unknown voxels reconstruct to exactly 0 (float rounding makes that
// inexact in valid files too); values stay finite and bounded either way.
#include <cstdint>
#include <span>
#include <vector>

#include "core/Expected.h"

namespace tessera {

class WaveletOctree;

// Encodes and decodes the format above (a friend of WaveletOctree).
struct WaveletOctreeCodec {
  static constexpr uint32_t kVersion = 1;
  static std::vector<uint8_t> Encode(const WaveletOctree& tree);
  static Expected<WaveletOctree> Decode(std::span<const uint8_t> bytes);

 private:
  struct Encoder;
  struct Parser;
};

}  // namespace tessera
