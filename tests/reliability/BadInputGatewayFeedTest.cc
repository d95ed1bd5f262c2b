// Bad-input matrix, rows "tessera/map_update", "tessera/grid" (gateway level) and
// "tessera/fusion_status" as the gateway applies them (gateway/MapFeed, the path
// app/GatewayCommand.cc runs for every sample it takes; docs/reliability.md).
// Per cell: the error (kind and reason), the counters (the feed's, and the world
// map's own in /api/status), the map unchanged bit for bit (its serialized wavelet
// tree, bounds, version and sessions), and then a good sample that lands exactly as
// in a gateway that never saw the bad one.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "dds/GridCodec.h"
#include "dds/MapUpdateCodec.h"
#include "gateway/MapFeed.h"
#include "gateway/WorldMap.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::ExpectTruncatedPayloadsRefused;
using reliability::FailsWith;

constexpr uint64_t kSession = 0x5e55'10ff'cafe'0001ull;

// Sample `sequence` of fusion session `session`: chunk (-1, 2) gets +0.5 on a
// diagonal stripe that moves with the sequence, chunk (0, 0) -0.25 on its first row.
MapUpdate Update(uint64_t sequence, uint64_t session = kSession) {
  MapUpdate u;
  u.session_id = session;
  u.sequence = sequence;
  u.stamp_ns = 1'700'000'000'000'000'000 + static_cast<int64_t>(sequence) * 100'000'000;
  u.cell_m = 0.05;
  u.clamp_log_odds = 7.0f;
  for (ChunkKey key : {ChunkKey{-1, 2}, ChunkKey{0, 0}}) {
    ChunkDelta d;
    d.key = key;
    d.revision = 2 * sequence;
    d.previous_revision = sequence == 1 ? 0 : 2 * sequence - 2;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    for (int i = 0; i < 64; ++i) {
      const int cell = key.cx < 0 ? i * 64 + (i + static_cast<int>(sequence)) % 64 : i;
      d.delta[static_cast<size_t>(cell)] = key.cx < 0 ? 0.5f : -0.25f;
      if (sequence == 1) d.newly_observed[static_cast<size_t>(cell / 64)] |= uint64_t{1} << (cell % 64);
    }
    u.chunks.push_back(std::move(d));
  }
  return u;
}

msg::MapUpdate Wire(const MapUpdate& u) {
  msg::MapUpdate m;
  EncodeMapUpdate(u, m);
  return m;
}

// Everything of a world map that a sample could change.
struct MapState {
  std::vector<uint8_t> wavelet;
  std::array<int64_t, 4> bounds;  // min_x, min_y, max_x, max_y
  uint64_t version = 0;
  std::vector<std::pair<uint64_t, uint64_t>> sessions;
  bool operator==(const MapState&) const = default;
};

MapState State(const WorldMap& map) {
  const WorldMapSnapshot s = map.snapshot();
  MapState st{s.wavelet, {s.bounds.min_x, s.bounds.min_y, s.bounds.max_x, s.bounds.max_y}, s.version, {}};
  for (const SessionSequence& q : s.sessions) st.sessions.emplace_back(q.session_id, q.last_sequence);
  std::sort(st.sessions.begin(), st.sessions.end());
  return st;
}

// A gateway's world map and feed.
struct Gateway {
  Gateway() : feed(map, MapFeedOptions{}) {}
  explicit Gateway(uint64_t samples) : Gateway() {
    for (uint64_t s = 1; s <= samples; ++s) EXPECT_TRUE(feed.onMapUpdate(Wire(Update(s))).ok());
  }
  uint64_t counter(const char* name) const { return map.status()["map"][name].get<uint64_t>(); }
  WorldMap map{WorldMapOptions{}};
  MapFeed feed;
};

// Cells only: rejected and skipped samples do not move the version, but two gateways
// that took different paths to the same cells need not agree on it.
bool SameCells(const WorldMap& a, const WorldMap& b) {
  MapState x = State(a), y = State(b);
  x.version = y.version = 0;
  return x == y;
}

// A gateway that took sample 1 of kSession is offered `bad`: it is rejected with
// `kind` and a reason containing `what`, counted by the feed and in the world map's
// status, and leaves the map as it was; sample 2 then lands as if `bad` had never come.
void ExpectRejected(const msg::MapUpdate& bad, ErrorKind kind, const std::string& what) {
  Gateway gw(1);
  const MapState before = State(gw.map);
  EXPECT_TRUE(FailsWith(gw.feed.onMapUpdate(bad), kind, what));
  EXPECT_EQ(gw.feed.counters().map_updates_rejected, 1u) << what;
  EXPECT_EQ(gw.counter("updates_rejected"), 1u) << what << ": not in the world map's status";
  EXPECT_NE(gw.feed.lastError().find(what), std::string::npos) << gw.feed.lastError();
  EXPECT_TRUE(State(gw.map) == before) << what << ": the map changed";
  auto r = gw.feed.onMapUpdate(Wire(Update(2)));
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  EXPECT_EQ(*r, ApplyOutcome::kApplied) << what;
  const Gateway clean(2);
  EXPECT_TRUE(SameCells(gw.map, clean.map)) << what << ": differs from a gateway that never saw it";
}

msg::MapUpdate Spoiled(const std::function<void(msg::MapUpdate&)>& spoil) {
  msg::MapUpdate m = Wire(Update(2));
  spoil(m);
  return m;
}

// --- tessera/map_update --------------------------------------------------------------

TEST(BadInputGatewayFeed, MapUpdate_Truncated) {
  // Cut on the wire: the generated type refuses it; the command hands that to onMalformed.
  ExpectTruncatedPayloadsRefused<msg::MapUpdatePubSubType>(Wire(Update(2)), {8u, 40u});
  Gateway gw(1);
  const MapState before = State(gw.map);
  const Error e = gw.feed.onMalformed(FeedTopic::kMapUpdate);
  EXPECT_EQ(e.kind, ErrorKind::kParse);
  EXPECT_EQ(gw.feed.counters().map_updates_rejected, 1u);
  EXPECT_EQ(gw.counter("updates_rejected"), 1u);
  EXPECT_TRUE(State(gw.map) == before);
  // Decodable but short: runs that stop before cell 4096, values missing for a run.
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[0].delta_runs().back() -= 1; }), ErrorKind::kInconsistent,
                 "cover");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[1].delta_values().pop_back(); }), ErrorKind::kInconsistent,
                 "delta_values");
}

TEST(BadInputGatewayFeed, MapUpdate_Oversized) {
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks().resize(1025, m.chunks()[0]); }), ErrorKind::kInconsistent,
                 "chunks, at most 1024");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[1].cx((1 << 23) + 1); }), ErrorKind::kOutOfRange,
                 "key beyond");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[1].delta_values()[0] = 14.5f; }), ErrorKind::kOutOfRange,
                 "2 * clamp");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.clamp_log_odds(1000.0f); }), ErrorKind::kOutOfRange,
                 "clamp_log_odds");
}

TEST(BadInputGatewayFeed, MapUpdate_NaN) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN(), kInf = std::numeric_limits<float>::infinity();
  ExpectRejected(Spoiled([&](msg::MapUpdate& m) { m.chunks()[0].delta_values()[3] = kNaN; }),
                 ErrorKind::kInvalidArgument, "non-finite");
  ExpectRejected(Spoiled([&](msg::MapUpdate& m) { m.chunks()[1].delta_values()[0] = -kInf; }),
                 ErrorKind::kInvalidArgument, "non-finite");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.cell_m(std::nan("")); }), ErrorKind::kOutOfRange, "cell_m");
  ExpectRejected(Spoiled([&](msg::MapUpdate& m) { m.clamp_log_odds(kInf); }), ErrorKind::kOutOfRange, "clamp_log_odds");
}

TEST(BadInputGatewayFeed, MapUpdate_Negative) {
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.clamp_log_odds(-7.0f); }), ErrorKind::kOutOfRange, "clamp_log_odds");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.cell_m(-0.05); }), ErrorKind::kOutOfRange, "cell_m");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.stamp_ns(-1); }), ErrorKind::kOutOfRange, "negative stamp_ns");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[0].cy(-(1 << 30)); }), ErrorKind::kOutOfRange, "key beyond");
}

TEST(BadInputGatewayFeed, MapUpdate_InconsistentSizes) {
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunk_cells(32); }), ErrorKind::kInconsistent, "chunk_cells 32");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.cell_m(0.1); }), ErrorKind::kOutOfRange, "differs from the gateway's");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[1].delta_values().push_back(1.0f); }),
                 ErrorKind::kInconsistent, "delta_values");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[0].delta_runs().back() += 1; }), ErrorKind::kInconsistent,
                 "exceed");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.chunks()[0].observed_runs() = {1, 2}; }),
                 ErrorKind::kInconsistent, "observed runs");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) {
                   m.chunks()[1].cx(m.chunks()[0].cx());
                   m.chunks()[1].cy(m.chunks()[0].cy());
                 }),
                 ErrorKind::kInconsistent, "twice");
}

TEST(BadInputGatewayFeed, MapUpdate_DuplicateOrOutOfOrderSequence) {
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.sequence_number(0); }), ErrorKind::kInvalidArgument, "sequence 0");
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.session_id(0); }), ErrorKind::kInvalidArgument, "session_id 0");
  // Sample 2 again (a re-delivered history) and sample 1 after it (out of order) are
  // skipped and counted: not errors, and the map does not move.
  Gateway gw(2);
  const MapState after2 = State(gw.map);
  for (uint64_t s : {2u, 1u, 2u}) {
    auto r = gw.feed.onMapUpdate(Wire(Update(s)));
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    EXPECT_EQ(*r, ApplyOutcome::kDuplicate) << s;
  }
  EXPECT_EQ(gw.counter("duplicates"), 3u);
  EXPECT_EQ(gw.feed.counters().map_updates_rejected, 0u);
  EXPECT_TRUE(State(gw.map) == after2);
  // A jump (4 after 2) is applied and counted as a gap of one lost sample.
  auto gap = gw.feed.onMapUpdate(Wire(Update(4)));
  ASSERT_TRUE(gap.ok());
  EXPECT_EQ(*gap, ApplyOutcome::kAppliedAfterGap);
  EXPECT_EQ(gw.counter("sequence_gaps"), 1u);
  EXPECT_EQ(gw.counter("updates_lost"), 1u);
  // A restarted fusion (another session) starts its own sequence at 1: applied.
  auto restart = gw.feed.onMapUpdate(Wire(Update(1, kSession + 1)));
  ASSERT_TRUE(restart.ok());
  EXPECT_EQ(*restart, ApplyOutcome::kApplied);
  EXPECT_EQ(gw.map.sessions().size(), 2u);
}

TEST(BadInputGatewayFeed, MapUpdate_FarTimestamps) {
  ExpectRejected(Spoiled([](msg::MapUpdate& m) { m.stamp_ns(std::numeric_limits<int64_t>::min()); }),
                 ErrorKind::kOutOfRange, "negative stamp_ns");
  // A stamp far ahead of the gateway's clock (another host's clock, or year 2262) is
  // not an ordering input: sample 3 stamped so lands exactly like sample 3 stamped
  // normally, and the next sample still follows by sequence.
  const Gateway normal(3);
  Gateway gw(2);
  msg::MapUpdate far = Wire(Update(3));
  far.stamp_ns(std::numeric_limits<int64_t>::max());
  auto r = gw.feed.onMapUpdate(far);
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  EXPECT_TRUE(SameCells(gw.map, normal.map));
  msg::MapUpdate past = Wire(Update(4));
  past.stamp_ns(1);  // 1970, after a stamp in 2262: still the next sample
  auto next = gw.feed.onMapUpdate(past);
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(*next, ApplyOutcome::kApplied);
}

// --- tessera/grid as the gateway applies it (seeding an empty map) ---------------------

class BadInputGatewaySeed : public ::testing::Test {
 protected:
  static msg::GridChunk Chunk(uint64_t revision, float value, int64_t stamp_ns = 1'700'000'000'000'000'000) {
    WorldGrid::Chunk c(WorldGrid::kChunkCells * WorldGrid::kChunkCells, WorldGrid::kUnknown);
    for (size_t i = 0; i < c.size(); i += 5) c[i] = value;
    msg::GridChunk m;
    EncodeGridChunk({2, -1}, c, 0.05, revision, stamp_ns, m);
    return m;
  }
  uint64_t WorldMapCounter(const char* name) const { return map.status()["map"][name].get<uint64_t>(); }
  WorldMap map{WorldMapOptions{}, SeedMode::kFromGrid};
  MapFeed feed{map, MapFeedOptions{}};
};

TEST_F(BadInputGatewaySeed, GridSeed_DuplicateOrOutOfOrder) {
  ASSERT_TRUE(feed.onGridChunk(Chunk(5, 2.0f)).ok());
  const MapState after5 = State(map);
  // The same revision again (transient-local re-delivery), and an older one after it:
  // ignored and counted, the newer values stay.
  for (auto [revision, value] : {std::pair{uint64_t{5}, 2.0f}, std::pair{uint64_t{4}, -3.0f}}) {
    auto r = feed.onGridChunk(Chunk(revision, value));
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE(*r) << "revision " << revision << " was applied over revision 5";
  }
  EXPECT_EQ(WorldMapCounter("grid_chunks_ignored"), 2u);
  EXPECT_TRUE(State(map) == after5);
  EXPECT_FLOAT_EQ(map.cell(2 * 64, -64), 2.0f);
  auto newer = feed.onGridChunk(Chunk(6, 1.0f));
  ASSERT_TRUE(newer.ok());
  EXPECT_TRUE(*newer);
  EXPECT_FLOAT_EQ(map.cell(2 * 64, -64), 1.0f);
}

TEST_F(BadInputGatewaySeed, GridSeed_FarTimestamps) {
  const MapState empty = State(map);
  EXPECT_TRUE(FailsWith(feed.onGridChunk(Chunk(5, 2.0f, -1)), ErrorKind::kOutOfRange, "negative stamp_ns"));
  EXPECT_EQ(feed.counters().grid_chunks_rejected, 1u);
  EXPECT_EQ(WorldMapCounter("updates_rejected"), 1u);
  EXPECT_TRUE(State(map) == empty);
  // Order is the revision, not the stamp: a far-future stamp neither blocks nor
  // outranks a later revision.
  ASSERT_TRUE(feed.onGridChunk(Chunk(5, 2.0f, std::numeric_limits<int64_t>::max())).ok());
  auto later = feed.onGridChunk(Chunk(6, 1.0f, 1));
  ASSERT_TRUE(later.ok());
  EXPECT_TRUE(*later);
  EXPECT_FLOAT_EQ(map.cell(2 * 64, -64), 1.0f);
}

TEST_F(BadInputGatewaySeed, GridSeed_Truncated) {
  // Cut on the wire (the codec-level cells are GridChunk_*, BadInputGridTest.cc).
  const MapState empty = State(map);
  EXPECT_EQ(feed.onMalformed(FeedTopic::kGrid).kind, ErrorKind::kParse);
  msg::GridChunk few = Chunk(5, 2.0f);
  few.log_odds().resize(100);
  EXPECT_TRUE(FailsWith(feed.onGridChunk(few), ErrorKind::kInconsistent, "100 values, expected 4096"));
  EXPECT_EQ(feed.counters().grid_chunks_rejected, 2u);
  EXPECT_EQ(feed.counters().grid_chunks_received, 0u);
  EXPECT_EQ(WorldMapCounter("updates_rejected"), 2u);
  EXPECT_TRUE(State(map) == empty);
}

// --- tessera/fusion_status: shown, never applied to the map ---------------------------

TEST(BadInputGatewayFeed, FusionStatus_Truncated) {
  Gateway gw(1);
  const MapState before = State(gw.map);
  EXPECT_EQ(gw.feed.onMalformed(FeedTopic::kFusionStatus).kind, ErrorKind::kParse);
  EXPECT_EQ(gw.feed.counters().fusion_status_malformed, 1u);
  gw.feed.publishStatus();
  const nlohmann::json s = gw.map.status();
  EXPECT_EQ(s["errors"]["fusion_status_malformed"].get<uint64_t>(), 1u);
  EXPECT_NE(s["errors"]["last_error"].get<std::string>().find("fusion status"), std::string::npos);
  EXPECT_TRUE(State(gw.map) == before);
}

}  // namespace
}  // namespace tessera
