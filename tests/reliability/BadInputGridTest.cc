// Bad-input matrix, row "tessera/grid" at the codec level (dds/GridCodec,
// docs/reliability.md): what the gateway decodes before it touches its map. The codec
// is stateless; its Status is the signal and the gateway counts it (its own tests
// cover that level, and revisions and stamps compared across chunks).
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "GridPubSubTypes.h"
#include "dds/GridCodec.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::ExpectTruncatedPayloadsRefused;
using reliability::FailsWith;

constexpr double kCellM = 0.05;
constexpr float kMaxAbs = 7.0f;

msg::GridChunk GoodChunk() {
  WorldGrid::Chunk c(WorldGrid::kChunkCells * WorldGrid::kChunkCells, WorldGrid::kUnknown);
  for (size_t i = 0; i < c.size(); i += 3) c[i] = -2.5f + static_cast<float>(i % 7);
  msg::GridChunk m;
  EncodeGridChunk({3, -4}, c, kCellM, 17, 1'700'000'000'000'000'000, m);
  return m;
}

TEST(BadInput, GridChunk_Truncated) {
  ExpectTruncatedPayloadsRefused<msg::GridChunkPubSubType>(GoodChunk(), {10u});
  msg::GridChunk few = GoodChunk();
  few.log_odds().resize(4095);
  EXPECT_TRUE(FailsWith(DecodeGridChunk(few, kCellM, kMaxAbs), ErrorKind::kInconsistent, "4095 values, expected 4096"));
}

TEST(BadInput, GridChunk_Oversized) {
  msg::GridChunk many = GoodChunk();
  many.log_odds().resize(4097, 0.0f);
  EXPECT_TRUE(
      FailsWith(DecodeGridChunk(many, kCellM, kMaxAbs), ErrorKind::kInconsistent, "4097 values, expected 4096"));
  // A chunk 22,400 km away (7e6 chunks of 3.2 m) would stretch the map's bounds and its
  // tile pyramid; every chunk fusion can write is within 2e7 m of the origin.
  for (auto [cx, cy] : {std::pair{7'000'000, 0}, std::pair{0, std::numeric_limits<int32_t>::min()}}) {
    msg::GridChunk far = GoodChunk();
    far.cx(cx);
    far.cy(cy);
    EXPECT_TRUE(
        FailsWith(DecodeGridChunk(far, kCellM, kMaxAbs), ErrorKind::kOutOfRange, "more than 2e7 m from the world origin"));
  }
  msg::GridChunk edge = GoodChunk();  // 6e6 chunks: 19,200 km, a UTM northing fits
  edge.cx(6'000'000);
  edge.cy(-6'000'000);
  EXPECT_TRUE(DecodeGridChunk(edge, kCellM, kMaxAbs).ok());
  msg::GridChunk big = GoodChunk();
  big.log_odds()[5] = 1e6f;
  EXPECT_TRUE(FailsWith(DecodeGridChunk(big, kCellM, kMaxAbs), ErrorKind::kOutOfRange, "outside"));
}

TEST(BadInput, GridChunk_NaN) {
  // NaN is "never observed" (idl/Grid.idl): accepted. Infinities are not log-odds fusion sends.
  msg::GridChunk unknown = GoodChunk();
  unknown.log_odds()[0] = std::numeric_limits<float>::quiet_NaN();
  auto d = DecodeGridChunk(unknown, kCellM, kMaxAbs);
  ASSERT_TRUE(d.ok());
  EXPECT_TRUE(std::isnan((*d->values)[0]));
  for (float v : {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()}) {
    msg::GridChunk inf = GoodChunk();
    inf.log_odds()[100] = v;
    EXPECT_TRUE(FailsWith(DecodeGridChunk(inf, kCellM, kMaxAbs), ErrorKind::kOutOfRange, "log-odds value"));
  }
  msg::GridChunk cell = GoodChunk();
  cell.cell_m(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(FailsWith(DecodeGridChunk(cell, kCellM, kMaxAbs), ErrorKind::kInconsistent, "differs from the map's"));
}

TEST(BadInput, GridChunk_Negative) {
  msg::GridChunk stamp = GoodChunk();
  stamp.stamp_ns(-1);
  EXPECT_TRUE(FailsWith(DecodeGridChunk(stamp, kCellM, kMaxAbs), ErrorKind::kOutOfRange, "negative stamp_ns -1"));
  msg::GridChunk cell = GoodChunk();
  cell.cell_m(-kCellM);
  EXPECT_TRUE(FailsWith(DecodeGridChunk(cell, kCellM, kMaxAbs), ErrorKind::kInconsistent, "differs from the map's"));
  msg::GridChunk low = GoodChunk();
  low.log_odds()[7] = -7.5f;  // below -clamp
  EXPECT_TRUE(FailsWith(DecodeGridChunk(low, kCellM, kMaxAbs), ErrorKind::kOutOfRange, "outside"));
  // Negative chunk indices and log-odds within the clamp are ordinary.
  msg::GridChunk ok = GoodChunk();
  ok.cx(-100);
  ok.log_odds()[7] = -7.0f;
  EXPECT_TRUE(DecodeGridChunk(ok, kCellM, kMaxAbs).ok());
}

TEST(BadInput, GridChunk_InconsistentSizes) {
  msg::GridChunk small = GoodChunk();
  small.chunk_cells(32);
  small.log_odds().resize(32 * 32);  // self-consistent, but not this map's chunks
  EXPECT_TRUE(
      FailsWith(DecodeGridChunk(small, kCellM, kMaxAbs), ErrorKind::kInconsistent, "chunk_cells 32, expected 64"));
  msg::GridChunk cell = GoodChunk();
  cell.cell_m(0.1);
  EXPECT_TRUE(FailsWith(DecodeGridChunk(cell, kCellM, kMaxAbs), ErrorKind::kInconsistent, "cell_m 0.1"));
}

}  // namespace
}  // namespace tessera
