#include "wavelet/WaveletOctreeCodec.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#include "wavelet/ByteCodec.h"
#include "wavelet/WaveletOctree.h"
#include "wavelet/WaveletOctreeNodes.h"

namespace tessera {

namespace {

constexpr uint8_t kMagic[4] = {'T', 'W', 'V', 'O'};
constexpr size_t kHeaderBytes = 4 + 4 + 8 + 4 + 4 + 4 + 4 + 8 + 8;
constexpr size_t kInnerRecordBytes = 1 + 1 + 7 * 4;
constexpr size_t kFineRecordBytes = 1 + 7 * 4;
constexpr size_t kCrcBytes = 4;

using wavelet_bytes::Crc32;
using wavelet_bytes::Reader;
using wavelet_bytes::Writer;

bool CoefficientOk(float v) { return std::isfinite(v) && std::abs(v) <= WaveletOctree::kMaxAbsCoefficient; }

}  // namespace

using namespace octree_detail;

struct WaveletOctreeCodec::Parser {
  Reader& r;
  WaveletOctree& m;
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
  bool readDetails(float d[7]) {
    for (int k = 0; k < 7; ++k) {
      d[k] = r.f32();
      if (!CoefficientOk(d[k])) return fail(ErrorKind::kOutOfRange, "detail coefficient not finite or too large");
    }
    return true;
  }
  bool parseFine(FineNode& f) {
    if (fine_left == 0 || r.pos + kFineRecordBytes > nodes_end)
      return fail(ErrorKind::kInconsistent, "more level-1 nodes than declared");
    --fine_left;
    f = FineNode{};
    f.observed = r.u8();
    if (!readDetails(f.d)) return false;
    if (PrunableFine(f)) return fail(ErrorKind::kInconsistent, "prunable level-1 node stored");
    return true;
  }
  bool parseInner(InnerNode& n, int level, bool is_root) {
    if (inner_left == 0 || r.pos + kInnerRecordBytes > nodes_end)
      return fail(ErrorKind::kInconsistent, "more nodes of level >= 2 than declared");
    --inner_left;
    n = InnerNode{};
    const uint8_t mask = r.u8();
    n.observed = r.u8();
    if (!readDetails(n.d)) return false;
    if (n.observed & mask) return fail(ErrorKind::kInconsistent, "observed bit set for a present child");
    n.child_mask = mask;
    if (!is_root && PrunableInner(n)) return fail(ErrorKind::kInconsistent, "prunable node stored");
    n.child_mask = 0;
    if (level == 2) {
      FineNode kids[8];
      for (int q = 0; q < 8; ++q)
        if ((mask & (1u << q)) && !parseFine(kids[q])) return false;
      if (mask != 0) StoreGroup(m.fine_, n, mask, kids);
      RecountFromFine(n, kids);
      return true;
    }
    InnerNode kids[8];
    for (int q = 0; q < 8; ++q)
      if ((mask & (1u << q)) && !parseInner(kids[q], level - 1, false)) return false;
    if (mask != 0) StoreGroup(m.inner_, n, mask, kids);
    RecountFromInner(n, level, kids);
    return true;
  }
};

struct WaveletOctreeCodec::Encoder {
  static void write(const WaveletOctree& m, Writer& w, const InnerNode& n, int level) {
    w.u8(n.child_mask);
    w.u8(n.observed);
    for (float d : n.d) w.f32(d);
    for (int q = 0, k = 0; q < 8; ++q) {
      if (!(n.child_mask & (1u << q))) continue;
      const uint32_t idx = n.children + static_cast<uint32_t>(k++);
      if (level == 2) {
        const FineNode& f = m.fine_.slots[idx];
        w.u8(f.observed);
        for (float d : f.d) w.f32(d);
      } else {
        write(m, w, m.inner_.slots[idx], level - 1);
      }
    }
  }
};

std::vector<uint8_t> WaveletOctreeCodec::Encode(const WaveletOctree& m) {
  std::vector<uint8_t> out;
  out.reserve(kHeaderBytes + (1 + m.inner_.live) * kInnerRecordBytes + m.fine_.live * kFineRecordBytes + kCrcBytes);
  Writer w{out};
  for (uint8_t c : kMagic) w.u8(c);
  w.u32(kVersion);
  w.f64(m.options_.voxel_m);
  w.u32(static_cast<uint32_t>(m.options_.max_root_level));
  w.f32(m.options_.clamp_log_odds);
  w.u32(static_cast<uint32_t>(m.root_level_));
  w.f32(m.root_scaling_);
  w.u64(1 + m.inner_.live);
  w.u64(m.fine_.live);
  Encoder::write(m, w, m.root_, m.root_level_);
  w.u32(Crc32(out.data(), out.size()));
  return out;
}

Expected<WaveletOctree> WaveletOctreeCodec::Decode(std::span<const uint8_t> bytes) {
  const std::string what = "wavelet octree: ";
  if (bytes.size() < kHeaderBytes + kInnerRecordBytes + kCrcBytes)
    return MakeError(ErrorKind::kParse, what + std::to_string(bytes.size()) + " bytes is too short (at least " +
                                            std::to_string(kHeaderBytes + kInnerRecordBytes + kCrcBytes) + ")");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0)
    return MakeError(ErrorKind::kParse, what + "bad magic (not a TWVO octree file)");
  Reader r{bytes, 4};
  const uint32_t version = r.u32();
  if (version != kVersion)
    return MakeError(ErrorKind::kParse, what + "unsupported version " + std::to_string(version) + " (this build reads " +
                                            std::to_string(kVersion) + ")");
  WaveletOctreeOptions options;
  options.voxel_m = r.f64();
  const uint32_t max_root_level = r.u32();
  options.clamp_log_odds = r.f32();
  const uint32_t root_level = r.u32();
  const float root_scaling = r.f32();
  const uint64_t inner_count = r.u64(), fine_count = r.u64();
  if (max_root_level > static_cast<uint32_t>(WaveletOctree::kMaxRootLevel))
    return MakeError(ErrorKind::kOutOfRange, what + "max root level " + std::to_string(max_root_level) + " out of range");
  options.max_root_level = static_cast<int>(max_root_level);
  if (auto s = options.validate(); !s) return MakeError(ErrorKind::kOutOfRange, what + s.error().message);
  if (root_level < static_cast<uint32_t>(WaveletOctree::kMinRootLevel) || root_level > max_root_level)
    return MakeError(ErrorKind::kOutOfRange, what + "root level " + std::to_string(root_level) + " out of range [" +
                                                 std::to_string(WaveletOctree::kMinRootLevel) + ", " +
                                                 std::to_string(max_root_level) + "]");
  if (!CoefficientOk(root_scaling)) return MakeError(ErrorKind::kOutOfRange, what + "root scaling not finite or too large");
  // The counts must account for the body exactly: checked before reserving anything, so
  // a hostile header cannot make the loader allocate more than the file's size warrants.
  const size_t body = bytes.size() - kHeaderBytes - kCrcBytes;
  if (inner_count == 0 || inner_count > body / kInnerRecordBytes || fine_count > body / kFineRecordBytes ||
      inner_count * kInnerRecordBytes + fine_count * kFineRecordBytes != body)
    return MakeError(ErrorKind::kInconsistent, what + "node counts (" + std::to_string(inner_count) + ", " +
                                                   std::to_string(fine_count) + ") do not match the size");
  WaveletOctree m(options);
  m.root_level_ = static_cast<int>(root_level);
  m.root_scaling_ = root_scaling;
  m.inner_.slots.reserve(static_cast<size_t>(inner_count - 1));
  m.fine_.slots.reserve(static_cast<size_t>(fine_count));
  Parser p{r, m, inner_count, fine_count, bytes.size() - kCrcBytes, {}};
  InnerNode root;
  if (!p.parseInner(root, m.root_level_, true)) return MakeError(p.kind, what + p.error);
  if (p.inner_left != 0 || p.fine_left != 0 || r.pos != p.nodes_end)
    return MakeError(ErrorKind::kInconsistent, what + "fewer nodes than declared");
  const uint32_t crc = Reader{bytes, p.nodes_end}.u32();
  if (crc != Crc32(bytes.data(), p.nodes_end)) return MakeError(ErrorKind::kParse, what + "checksum mismatch");
  m.root_ = root;
  return m;
}

std::vector<uint8_t> WaveletOctree::serialize() const { return WaveletOctreeCodec::Encode(*this); }

Expected<WaveletOctree> WaveletOctree::Deserialize(std::span<const uint8_t> bytes) {
  return WaveletOctreeCodec::Decode(bytes);
}

}  // namespace tessera
