#include "wavelet/WaveletMapCodec.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#include "wavelet/ByteCodec.h"
#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletNodes.h"

namespace tessera {

namespace {

constexpr uint8_t kMagic[4] = {'T', 'W', 'V', 'M'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 4 + 4 + 8 + 4 + 4 + 8 + 8;
constexpr size_t kInnerRecordBytes = 1 + 2 + 12;
constexpr size_t kFineRecordBytes = 12;
constexpr size_t kCrcBytes = 4;

using wavelet_bytes::Crc32;
using wavelet_bytes::Reader;
using wavelet_bytes::Writer;

bool CoefficientOk(float v) { return std::isfinite(v) && std::abs(v) <= WaveletMap::kMaxAbsCoefficient; }

}  // namespace

using namespace wavelet_detail;

struct WaveletMapCodec::Encoder {
  static void writeInner(const WaveletMap& m, Writer& w, const InnerNode& n, int level) {
    w.u8(n.child_mask);
    w.u16(n.observed);
    for (float d : n.d) w.f32(d);
    for (int q = 0, k = 0; q < 4; ++q) {
      if (!(n.child_mask & (1u << q))) continue;
      const uint32_t idx = n.children + static_cast<uint32_t>(k++);
      if (level == 2) {
        for (float d : m.fine_.slots[idx].d) w.f32(d);
      } else {
        writeInner(m, w, m.inner_.slots[idx], level - 1);
      }
    }
  }
};

struct WaveletMapCodec::Parser {
  Reader& r;
  WaveletMap& m;
  uint64_t inner_left, fine_left;
  size_t nodes_end;
  std::string error;
  ErrorKind kind = ErrorKind::kInconsistent;

  bool fail(ErrorKind k, std::string msg) {
    if (error.empty()) {
      kind = k;
      error = std::move(msg) + " (byte " + std::to_string(r.pos) + ")";
    }
    return false;
  }
  bool readDetails(float d[3]) {
    for (int k = 0; k < 3; ++k) {
      d[k] = r.f32();
      if (!CoefficientOk(d[k])) return fail(ErrorKind::kOutOfRange, "detail coefficient not finite or too large");
    }
    return true;
  }
  bool parseInner(InnerNode& n, int level, bool is_root) {
    if (inner_left == 0 || r.pos + kInnerRecordBytes > nodes_end)
      return fail(ErrorKind::kInconsistent, "more inner nodes than declared");
    --inner_left;
    n = InnerNode{};
    n.child_mask = r.u8();
    n.observed = r.u16();
    if (!readDetails(n.d)) return false;
    if (n.child_mask > 0xF) return fail(ErrorKind::kInconsistent, "child mask has bits above 4");
    if (level == 2) {
      for (int q = 0; q < 4; ++q) {
        const unsigned nib = (n.observed >> (4 * q)) & 0xFu;
        if (!(n.child_mask & (1u << q)) && nib != 0 && nib != 0xF)
          return fail(ErrorKind::kInconsistent, "pruned block is partly observed");
      }
    } else {
      if (n.observed > 0xF) return fail(ErrorKind::kInconsistent, "observed bits above 4 on a coarse node");
      if (n.observed & n.child_mask) return fail(ErrorKind::kInconsistent, "observed bit set for a present child");
    }
    if (!is_root && PrunableInner(n, level)) return fail(ErrorKind::kInconsistent, "prunable node stored");
    const int k = Popcount(n.child_mask);
    if (k == 0) {
      n.observed_count = level <= 15 ? static_cast<uint32_t>(level == 2 ? Popcount(n.observed) : Popcount(n.observed) * CellsAt(level - 1)) : 0;
      return true;
    }
    if (level == 2) {
      FineNode kids[4];
      for (int q = 0; q < 4; ++q) {
        if (!(n.child_mask & (1u << q))) continue;
        if (fine_left == 0 || r.pos + kFineRecordBytes > nodes_end)
          return fail(ErrorKind::kInconsistent, "more finest nodes than declared");
        --fine_left;
        if (!readDetails(kids[q].d)) return false;
        if (PrunableFine(kids[q], (n.observed >> (4 * q)) & 0xFu))
          return fail(ErrorKind::kInconsistent, "prunable finest node stored");
      }
      const uint8_t mask = n.child_mask;
      n.child_mask = 0;
      StoreGroup(m.fine_, n, mask, kids);
      n.observed_count = static_cast<uint32_t>(Popcount(n.observed));
      return true;
    }
    InnerNode kids[4];
    for (int q = 0; q < 4; ++q)
      if ((n.child_mask & (1u << q)) && !parseInner(kids[q], level - 1, false)) return false;
    const uint8_t mask = n.child_mask;
    n.child_mask = 0;
    StoreGroup(m.inner_, n, mask, kids);
    RecountInner(n, level, kids);
    return true;
  }
};

std::vector<uint8_t> WaveletMapCodec::Encode(const WaveletMap& m) {
  std::vector<uint8_t> out;
  out.reserve(kHeaderBytes + (1 + m.inner_.live) * kInnerRecordBytes + m.fine_.live * kFineRecordBytes + kCrcBytes);
  Writer w{out};
  for (uint8_t c : kMagic) w.u8(c);
  w.u32(kVersion);
  w.f64(m.cell_m_);
  w.u32(static_cast<uint32_t>(m.root_level_));
  w.f32(m.root_scaling_);
  w.u64(1 + m.inner_.live);
  w.u64(m.fine_.live);
  Encoder::writeInner(m, w, m.root_, m.root_level_);
  w.u32(Crc32(out.data(), out.size()));
  return out;
}

Expected<WaveletMap> WaveletMapCodec::Decode(std::span<const uint8_t> bytes) {
  if (bytes.size() < kHeaderBytes + kInnerRecordBytes + kCrcBytes)
    return MakeError(ErrorKind::kParse, "wavelet map: " + std::to_string(bytes.size()) + " bytes is too short");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) return MakeError(ErrorKind::kParse, "wavelet map: bad magic");
  Reader r{bytes, 4};
  const uint32_t version = r.u32();
  if (version != kVersion)
    return MakeError(ErrorKind::kParse, "wavelet map: unsupported version " + std::to_string(version));
  const double cell_m = r.f64();
  const uint32_t root_level = r.u32();
  const float root_scaling = r.f32();
  const uint64_t inner_count = r.u64(), fine_count = r.u64();
  WaveletMapOptions options{cell_m};
  if (!options.validate()) return MakeError(ErrorKind::kOutOfRange, "wavelet map: cell size out of range");
  if (root_level < WaveletMap::kMinRootLevel || root_level > WaveletMap::kMaxRootLevel)
    return MakeError(ErrorKind::kOutOfRange, "wavelet map: root level " + std::to_string(root_level) + " out of range");
  if (!CoefficientOk(root_scaling))
    return MakeError(ErrorKind::kOutOfRange, "wavelet map: root scaling not finite or too large");
  const size_t body = bytes.size() - kHeaderBytes - kCrcBytes;
  if (inner_count == 0 || inner_count > body / kInnerRecordBytes || fine_count > body / kFineRecordBytes ||
      inner_count * kInnerRecordBytes + fine_count * kFineRecordBytes != body)
    return MakeError(ErrorKind::kInconsistent, "wavelet map: node counts do not match the size");
  WaveletMap m(options);
  m.root_level_ = static_cast<int>(root_level);
  m.root_scaling_ = root_scaling;
  m.inner_.slots.reserve(static_cast<size_t>(inner_count - 1));
  m.fine_.slots.reserve(static_cast<size_t>(fine_count));
  Parser p{r, m, inner_count, fine_count, bytes.size() - kCrcBytes, {}};
  InnerNode root;
  if (!p.parseInner(root, m.root_level_, true)) return MakeError(p.kind, "wavelet map: " + p.error);
  if (p.inner_left != 0 || p.fine_left != 0 || r.pos != p.nodes_end)
    return MakeError(ErrorKind::kInconsistent, "wavelet map: fewer nodes than declared");
  const uint32_t crc = Reader{bytes, p.nodes_end}.u32();
  if (crc != Crc32(bytes.data(), p.nodes_end)) return MakeError(ErrorKind::kParse, "wavelet map: checksum mismatch");
  m.root_ = root;
  return m;
}

std::vector<uint8_t> WaveletMap::serialize() const { return WaveletMapCodec::Encode(*this); }

Expected<WaveletMap> WaveletMap::Deserialize(std::span<const uint8_t> bytes) { return WaveletMapCodec::Decode(bytes); }

}  // namespace tessera
