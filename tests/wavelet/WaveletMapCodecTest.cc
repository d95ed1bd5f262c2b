#include "wavelet/WaveletMapCodec.h"

#include <gtest/gtest.h>

#include <cstring>
#include <span>
#include <vector>

#include "wavelet/WaveletMap.h"
#include "wavelet/WaveletTestSupport.h"

namespace tessera {
namespace {

using namespace tessera::testing;

uint32_t TestCrc32(const uint8_t* p, size_t n) {  // bitwise, independent of the library's table
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}
void Reseal(std::vector<uint8_t>& b) {
  const uint32_t c = TestCrc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + static_cast<size_t>(i)] = static_cast<uint8_t>(c >> (8 * i));
}

TEST(WaveletMapPersistenceTest, RoundTrip) {
  WaveletMap m = RandomMap(41);
  const std::vector<uint8_t> bytes = m.serialize();
  auto back = WaveletMap::Deserialize(bytes);
  ASSERT_TRUE(back.ok()) << back.error().ToString();
  EXPECT_EQ(back->nodeCount(), m.nodeCount());
  EXPECT_EQ(back->rootLevel(), m.rootLevel());
  EXPECT_EQ(back->cellSize(), 0.05);
  EXPECT_EQ(back->observedCount(), m.observedCount());
  for (int64_t y = -210; y < 210; ++y)
    for (int64_t x = -210; x < 210; ++x) {
      ASSERT_EQ(back->cell(x, y), m.cell(x, y));
      ASSERT_EQ(back->observed(x, y), m.observed(x, y));
    }
  EXPECT_EQ(back->serialize(), bytes);
  // A loaded map keeps working.
  ASSERT_TRUE(back->addDelta(500, 500, 1.0f).ok());
  EXPECT_NEAR(back->cell(500, 500), 1.0f, kTol);
  // An empty map round-trips too.
  auto empty = WaveletMap::Deserialize(WaveletMap().serialize());
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->nodeCount(), 1u);
}

TEST(WaveletMapPersistenceTest, RejectsTruncatedAndCorruptedBytes) {
  // Small (every prefix and every byte is tried), but with all node kinds.
  const std::vector<uint8_t> bytes = RandomMap(42, 30).serialize();
  for (size_t n = 0; n < bytes.size(); ++n)
    ASSERT_FALSE(WaveletMap::Deserialize(std::span(bytes.data(), n)).ok()) << "truncated to " << n;
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(WaveletMap::Deserialize(longer).ok());
  // Every single-byte change is caught (structure or, failing that, the CRC).
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::vector<uint8_t> b = bytes;
    b[i] ^= static_cast<uint8_t>(1u << (i % 8));
    ASSERT_FALSE(WaveletMap::Deserialize(b).ok()) << "byte " << i;
  }
}

TEST(WaveletMapPersistenceTest, RejectsStructuralErrorsEvenWithAValidChecksum) {
  WaveletMap m;
  ASSERT_TRUE(m.addDelta(0, 0, 1.0f).ok());
  ASSERT_TRUE(m.addDelta(5, 1, 2.0f).ok());
  const std::vector<uint8_t> good = m.serialize();
  ASSERT_TRUE(WaveletMap::Deserialize(good).ok());
  auto expect_kind = [](std::vector<uint8_t> b, ErrorKind kind, const char* what) {
    Reseal(b);
    auto r = WaveletMap::Deserialize(b);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.error().kind, kind) << what << ": " << r.error().ToString();
  };
  // Header: magic 0..3, version 4..7, cell 8..15, root level 16..19, root scaling
  // 20..23, inner count 24..31, finest count 32..39; root record: mask 40, observed
  // 41..42, details 43..54.
  {
    auto b = good;
    b[0] = 'X';
    expect_kind(b, ErrorKind::kParse, "magic");
  }
  {
    auto b = good;
    b[4] = 2;
    expect_kind(b, ErrorKind::kParse, "version");
  }
  {
    auto b = good;
    const double bad = -1.0;
    std::memcpy(&b[8], &bad, 8);
    expect_kind(b, ErrorKind::kOutOfRange, "cell size");
  }
  {
    auto b = good;
    b[16] = 99;
    expect_kind(b, ErrorKind::kOutOfRange, "root level");
  }
  {
    auto b = good;
    const float nan = NAN;
    std::memcpy(&b[20], &nan, 4);
    expect_kind(b, ErrorKind::kOutOfRange, "root scaling");
  }
  {
    auto b = good;
    b[24] += 1;
    expect_kind(b, ErrorKind::kInconsistent, "inner count");
  }
  {
    auto b = good;
    b[40] |= 0x10;
    expect_kind(b, ErrorKind::kInconsistent, "child mask");
  }
  {
    auto b = good;
    const float inf = INFINITY;
    std::memcpy(&b[43], &inf, 4);
    expect_kind(b, ErrorKind::kOutOfRange, "root detail");
  }
  {
    // The map's root (level 4) has one child, quadrant 3: an observed bit for it says
    // "pruned and wholly observed" about a child that is present.
    auto b = good;
    b[41] |= 0x08;
    expect_kind(b, ErrorKind::kInconsistent, "observed bit of a present child");
  }
  {
    // A finest node whose cells are all observed with its details zeroed is prunable:
    // not the canonical form serialize() writes.
    WaveletMap f;
    const float v[4] = {1, 2, 3, 4};
    ASSERT_TRUE(f.addPatch({0, 0, 2, 2}, v).ok());
    auto b = f.serialize();
    ASSERT_TRUE(WaveletMap::Deserialize(b).ok());
    std::memset(&b[b.size() - 4 - 12], 0, 12);  // the last record is that finest node
    expect_kind(b, ErrorKind::kInconsistent, "prunable finest node");
  }
}

}  // namespace
}  // namespace tessera
