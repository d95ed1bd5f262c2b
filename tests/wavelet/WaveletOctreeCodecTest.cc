#include "wavelet/WaveletOctreeCodec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "wavelet/WaveletOctree.h"
#include "wavelet/WaveletOctreeTestSupport.h"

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
void PutU64(std::vector<uint8_t>& b, size_t at, uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + static_cast<size_t>(i)] = static_cast<uint8_t>(v >> (8 * i));
}

// Header offsets: magic 0..3, version 4..7, voxel size 8..15, max root level 16..19,
// clamp 20..23, root level 24..27, root scaling 28..31, node counts 32..39 and 40..47;
// root record: child mask 48, observed bits 49, details 50..77; its first child at 78.
constexpr size_t kRootRecord = 48;

TEST(WaveletOctreePersistenceTest, RoundTrip) {
  WaveletOctree t = RandomOctree(41);
  const std::vector<uint8_t> bytes = t.serialize();
  auto back = WaveletOctree::Deserialize(bytes);
  ASSERT_TRUE(back.ok()) << back.error().ToString();
  EXPECT_EQ(back->nodeCount(), t.nodeCount());
  EXPECT_EQ(back->nodeCountsByLevel(), t.nodeCountsByLevel());
  EXPECT_EQ(back->rootLevel(), t.rootLevel());
  EXPECT_EQ(back->options().voxel_m, 0.05);
  EXPECT_EQ(back->options().max_root_level, 21);
  EXPECT_EQ(back->options().clamp_log_odds, 7.0f);
  EXPECT_EQ(back->observedCount(), t.observedCount());
  for (int64_t z = -42; z < 42; ++z)
    for (int64_t y = -42; y < 42; ++y)
      for (int64_t x = -42; x < 42; ++x) {
        const VoxelRead a = t.voxel({x, y, z}), b = back->voxel({x, y, z});
        ASSERT_EQ(a.log_odds, b.log_odds) << x << " " << y << " " << z;
        ASSERT_EQ(a.state, b.state) << x << " " << y << " " << z;
      }
  for (int level = 1; level <= t.rootLevel(); ++level) {
    auto a = t.block({level, -1, 0, 0}), b = back->block({level, -1, 0, 0});
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->mean_log_odds, b->mean_log_odds);
    EXPECT_EQ(a->observed_voxels, b->observed_voxels);
  }
  EXPECT_EQ(back->serialize(), bytes);
  // A loaded tree keeps working, growth included.
  ASSERT_TRUE(back->addDelta({5000, 5000, -5000}, 1.0f).ok());
  EXPECT_NEAR(back->voxel({5000, 5000, -5000}).log_odds, 1.0f, 1e-5);
  EXPECT_NEAR(back->voxel({3, 4, 5}).log_odds, t.voxel({3, 4, 5}).log_odds, 1e-5);
  // An empty tree round-trips too.
  auto empty = WaveletOctree::Deserialize(WaveletOctree().serialize());
  ASSERT_TRUE(empty.ok()) << empty.error().ToString();
  EXPECT_EQ(empty->nodeCount(), 1u);
  EXPECT_EQ(WaveletOctree().serialize().size(), kRootRecord + 30 + 4);
}

TEST(WaveletOctreePersistenceTest, RejectsTruncatedAndCorruptedBytes) {
  // Small (every prefix and every bit position is tried), but with every node kind.
  const std::vector<uint8_t> bytes = RandomOctree(42, 12).serialize();
  for (size_t n = 0; n < bytes.size(); ++n) {
    auto r = WaveletOctree::Deserialize(std::span(bytes.data(), n));
    ASSERT_FALSE(r.ok()) << "truncated to " << n;
    ASSERT_FALSE(r.error().message.empty());
  }
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(WaveletOctree::Deserialize(longer).ok());
  // Every single-bit change is caught (structure or, failing that, the CRC).
  for (size_t i = 0; i < bytes.size(); ++i)
    for (int bit = 0; bit < 8; bit += 3) {
      std::vector<uint8_t> b = bytes;
      b[i] ^= static_cast<uint8_t>(1u << bit);
      ASSERT_FALSE(WaveletOctree::Deserialize(b).ok()) << "byte " << i << " bit " << bit;
    }
}

TEST(WaveletOctreePersistenceTest, RefusesGarbageAndWrongVersionWithClearMessages) {
  const std::vector<uint8_t> good = RandomOctree(43, 20).serialize();
  auto message = [](const std::vector<uint8_t>& b) {
    auto r = WaveletOctree::Deserialize(b);
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : r.error().message;
  };
  {
    auto b = good;
    b[4] = 2;
    Reseal(b);
    const std::string m = message(b);
    EXPECT_NE(m.find("unsupported version 2"), std::string::npos) << m;
  }
  {
    auto b = good;
    b[1] = 'X';
    EXPECT_NE(message(b).find("bad magic"), std::string::npos);
  }
  EXPECT_NE(message({'T', 'W', 'V', 'O'}).find("too short"), std::string::npos);
  EXPECT_NE(message({}).find("too short"), std::string::npos);
  // The 2D map's file is not an octree.
  EXPECT_NE(message({'T', 'W', 'V', 'M', 1, 0, 0, 0}).find("too short"), std::string::npos);
  // Random bytes, with and without a valid header in front.
  const uint32_t seed = 314159;
  std::printf("[ seed ] %u\n", seed);
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> b(static_cast<size_t>(rng() % 400));
    for (auto& v : b) v = static_cast<uint8_t>(rng());
    if (trial % 2 == 1 && b.size() >= 48) std::memcpy(b.data(), good.data(), 48);
    if (trial % 4 == 3 && b.size() >= 4) Reseal(b);
    auto r = WaveletOctree::Deserialize(b);
    ASSERT_FALSE(r.ok()) << "trial " << trial;
    ASSERT_FALSE(r.error().message.empty());
  }
}

TEST(WaveletOctreePersistenceTest, RefusesHostileHeadersBeforeAllocating) {
  WaveletOctree t;
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 1.0f).ok());
  ASSERT_TRUE(t.addDelta({5, 1, -3}, 2.0f).ok());
  const std::vector<uint8_t> good = t.serialize();
  ASSERT_TRUE(WaveletOctree::Deserialize(good).ok());
  auto expect_refused = [](std::vector<uint8_t> b, ErrorKind kind, const char* words) {
    Reseal(b);
    auto r = WaveletOctree::Deserialize(b);
    ASSERT_FALSE(r.ok()) << words;
    EXPECT_EQ(r.error().kind, kind) << r.error().ToString();
    EXPECT_NE(r.error().message.find(words), std::string::npos) << r.error().message;
  };
  {  // 2^60 nodes claimed by a 200-byte file: refused by the size check, nothing reserved
    auto b = good;
    PutU64(b, 32, uint64_t{1} << 60);
    expect_refused(b, ErrorKind::kInconsistent, "node counts");
    PutU64(b, 32, 1);
    PutU64(b, 40, ~uint64_t{0});
    expect_refused(b, ErrorKind::kInconsistent, "node counts");
  }
  {
    auto b = good;
    const double bad = -1.0;
    std::memcpy(&b[8], &bad, 8);
    expect_refused(b, ErrorKind::kOutOfRange, "voxel_m");
  }
  {
    auto b = good;
    b[16] = 99;
    expect_refused(b, ErrorKind::kOutOfRange, "max root level 99");
  }
  {
    auto b = good;
    const float nan = NAN;
    std::memcpy(&b[20], &nan, 4);
    expect_refused(b, ErrorKind::kOutOfRange, "clamp_log_odds");
  }
  {
    auto b = good;
    b[24] = 22;
    expect_refused(b, ErrorKind::kOutOfRange, "root level 22");
    b[24] = 1;
    expect_refused(b, ErrorKind::kOutOfRange, "root level 1");
  }
  {
    auto b = good;
    const float inf = INFINITY;
    std::memcpy(&b[28], &inf, 4);
    expect_refused(b, ErrorKind::kOutOfRange, "root scaling");
  }
  {
    auto b = good;
    const float huge = 1e20f;
    std::memcpy(&b[kRootRecord + 2], &huge, 4);
    expect_refused(b, ErrorKind::kOutOfRange, "detail coefficient");
  }
  {  // an observed bit on a present child
    auto b = good;
    b[kRootRecord + 1] = b[kRootRecord];
    expect_refused(b, ErrorKind::kInconsistent, "observed bit set for a present child");
  }
  {  // one more child than the records hold
    auto b = good;
    b[kRootRecord] = 0xFF;
    expect_refused(b, ErrorKind::kInconsistent, "than declared");
  }
  {
    auto b = good;
    b[b.size() - 1] ^= 1;
    auto r = WaveletOctree::Deserialize(b);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("checksum"), std::string::npos);
  }
}

TEST(WaveletOctreePersistenceTest, RefusesNonCanonicalPrunableNodes) {
  // A level-1 node whose details are zero and whose voxels are all observed should
  // have been pruned: the loader refuses it even with a valid checksum.
  WaveletOctree t;
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 1.0f).ok());
  std::vector<uint8_t> b = t.serialize();
  // Root (level 2) -> its child 7 (block [0, 2)^3) is the one level-1 node, at 78.
  ASSERT_EQ(b.size(), kRootRecord + 30 + 29 + 4);
  b[78] = 0xFF;
  for (size_t i = 79; i < 79 + 28; ++i) b[i] = 0;
  Reseal(b);
  auto r = WaveletOctree::Deserialize(b);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(r.error().message.find("prunable level-1 node"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace tessera
