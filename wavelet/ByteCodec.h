#pragma once
// The little-endian byte writer and reader, and the CRC-32, that the wavelet file
// formats share (WaveletMapCodec.h, WaveletOctreeCodec.h). The CRC is zlib's
// (IEEE 802.3), already a dependency of the library.
#include <zlib.h>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace tessera::wavelet_bytes {

inline uint32_t Crc32(const uint8_t* p, size_t n) { return static_cast<uint32_t>(crc32_z(0, p, n)); }

struct Writer {
  std::vector<uint8_t>& out;
  void le(uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void u8(uint8_t v) { out.push_back(v); }
  void u16(uint16_t v) { le(v, 2); }
  void u32(uint32_t v) { le(v, 4); }
  void u64(uint64_t v) { le(v, 8); }
  void f32(float v) { u32(std::bit_cast<uint32_t>(v)); }
  void f64(double v) { u64(std::bit_cast<uint64_t>(v)); }
};

// Reads without bounds checks: every caller checks the bytes are there first.
struct Reader {
  std::span<const uint8_t> in;
  size_t pos = 0;
  uint64_t le(int bytes) {
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(in[pos + static_cast<size_t>(i)]) << (8 * i);
    pos += static_cast<size_t>(bytes);
    return v;
  }
  uint8_t u8() { return static_cast<uint8_t>(le(1)); }
  uint16_t u16() { return static_cast<uint16_t>(le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(le(4)); }
  uint64_t u64() { return le(8); }
  float f32() { return std::bit_cast<float>(u32()); }
  double f64() { return std::bit_cast<double>(u64()); }
};

}  // namespace tessera::wavelet_bytes
