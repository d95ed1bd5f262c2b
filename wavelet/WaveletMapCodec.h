#pragma once
// The wavelet map's file format (WaveletMap::serialize and WaveletMap::Deserialize), all
// little-endian:
//   header   "TWVM", u32 version (1), f64 cell size (m), u32 root level, f32 root
//            scaling, u64 inner node count (root included), u64 finest node count;
//   nodes    depth-first from the root: an inner node is u8 child mask, u16 observed
//            bits, 3 x f32 details, then its present children in order 0..3 (those of
//            a level-2 node are finest nodes, 3 x f32 details each; above, inner nodes);
//   trailer  u32 CRC-32 (IEEE 802.3) of every byte before it.
// The loader accepts only the canonical pruned form that serialize() writes, so an
// accepted file serializes back to the same bytes; everything is validated (sizes,
// finite and bounded values, tree structure, checksum) and malformed bytes give
// kParse / kInconsistent / kOutOfRange, never a crash.
#include <cstdint>
#include <span>
#include <vector>

#include "core/Expected.h"

namespace tessera {

class WaveletMap;

// Encodes and decodes the format above (a friend of WaveletMap).
struct WaveletMapCodec {
  static std::vector<uint8_t> Encode(const WaveletMap& map);
  static Expected<WaveletMap> Decode(std::span<const uint8_t> bytes);

 private:
  struct Encoder;
  struct Parser;
};

}  // namespace tessera
