// Fusion split by region, as the gateway hears it: several fusion processes on one
// domain, each shard I of N with its own fusion_id and session, writing deltas of
// disjoint chunks. The map takes all of them (no shard's session is a restart of
// another: no gaps, no end of seeding), and /api/status lists every shard with its
// liveness, while the top-level totals stay one shard's. Times are passed in, so
// nothing here waits.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dds/MapUpdateCodec.h"
#include "gateway/MapFeed.h"
#include "gateway/WorldMap.h"

namespace tessera {
namespace {

constexpr int64_t kSecondNs = 1'000'000'000;

// One shard's side in miniature: its session, its sequence and one chunk of its own.
struct Shard {
  int index = 0, count = 2;
  uint64_t session = 0;
  ChunkKey chunk;
  uint64_t sequence = 0, fused = 0, foreign = 0;

  std::string fusionId() const { return "fusion-" + std::to_string(index) + "-of-" + std::to_string(count); }

  // The next delta of its chunk: one more cell set to 0.5 (cell `sequence`).
  msg::MapUpdate delta() {
    MapUpdate u;
    u.session_id = session;
    u.sequence = ++sequence;
    u.stamp_ns = 1'700'000'000'000'000'000;
    u.cell_m = 0.05;
    u.clamp_log_odds = 7.0f;
    ChunkDelta d;
    d.key = chunk;
    d.revision = sequence;
    d.previous_revision = sequence - 1;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    d.delta[static_cast<size_t>(sequence)] = 0.5f;
    u.chunks.push_back(std::move(d));
    ++fused;
    msg::MapUpdate m;
    EncodeMapUpdate(u, m);
    return m;
  }
  // Its status after the deltas written so far (all published).
  msg::FusionStatus status() const {
    msg::FusionStatus s;
    s.fusion_id(fusionId());
    s.session_id(session);
    s.shard_index(index);
    s.shard_count(count);
    s.map_update_sequence(sequence);
    s.samples_received(fused + foreign);
    s.samples_fused(fused);
    s.samples_fused_published(fused);
    s.samples_foreign(foreign);
    return s;
  }
};

struct Gateway {
  WorldMap map{WorldMapOptions{}, SeedMode::kFromGrid};
  MapFeed feed{map, MapFeedOptions{}};
  nlohmann::json status(int64_t now_ns) {
    feed.publishStatus(now_ns);
    return map.status();
  }
  bool holds(const Shard& s, int cells) const {
    for (int i = 1; i <= cells; ++i)
      if (std::abs(map.cell(int64_t{s.chunk.cx} * 64 + i, int64_t{s.chunk.cy} * 64) - 0.5f) > 1e-4f) return false;
    return true;
  }
};

// The entry of `fusion_id` in /api/status's fusion_shards (null when absent).
nlohmann::json ShardEntry(const nlohmann::json& status, const std::string& fusion_id) {
  for (const nlohmann::json& s : status.value("fusion_shards", nlohmann::json::array()))
    if (s["fusion_id"] == fusion_id) return s;
  return nullptr;
}

TEST(MapFeedShards, TwoShardsDeltasAllReachTheMapAsTwoSessionsNotARestart) {
  Gateway g;
  Shard a{0, 2, 0xaaaa'0000'0000'0001ull, ChunkKey{0, 0}};
  Shard b{1, 2, 0xbbbb'0000'0000'0002ull, ChunkKey{5, -3}};
  a.foreign = 7;
  b.foreign = 11;
  const int64_t t0 = 100 * kSecondNs;
  g.feed.onFusionStatus(a.status(), t0);
  g.feed.onFusionStatus(b.status(), t0);
  // Interleaved, as the two writers' samples reach the gateway.
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(*g.feed.onMapUpdate(a.delta()), ApplyOutcome::kApplied);
    ASSERT_EQ(*g.feed.onMapUpdate(b.delta()), ApplyOutcome::kApplied);
  }
  EXPECT_TRUE(g.holds(a, 3));
  EXPECT_TRUE(g.holds(b, 3));
  EXPECT_EQ(g.map.sessions().size(), 2u);
  // A concurrent shard is no restart: seeding from tessera/grid goes on for both.
  EXPECT_TRUE(g.map.seeding());
  std::vector<float> values(ChunkDelta::kCells, 1.0f);
  EXPECT_TRUE(g.map.seedChunk(ChunkKey{9, 9}, 1, values.data()));

  g.feed.onFusionStatus(a.status(), t0 + kSecondNs);
  g.feed.onFusionStatus(b.status(), t0 + kSecondNs);
  const nlohmann::json st = g.status(t0 + kSecondNs + kSecondNs / 2);
  EXPECT_EQ(st["map"]["sequence_gaps"], 0) << st.dump();
  EXPECT_EQ(st["map"]["late_joins"], 0) << st.dump();
  EXPECT_EQ(st["map"]["duplicates"], 0) << st.dump();
  EXPECT_EQ(st["map_caught_up"], true) << st.dump();
  ASSERT_EQ(st["fusion_shards"].size(), 2u) << st.dump();
  // In shard order.
  EXPECT_EQ(st["fusion_shards"][0]["fusion_id"], "fusion-0-of-2") << st.dump();
  const nlohmann::json sa = ShardEntry(st, "fusion-0-of-2"), sb = ShardEntry(st, "fusion-1-of-2");
  ASSERT_TRUE(sa.is_object() && sb.is_object()) << st.dump();
  EXPECT_EQ(sa["shard"], 0);
  EXPECT_EQ(sb["shard"], 1);
  EXPECT_EQ(sa["count"], 2);
  EXPECT_EQ(sb["count"], 2);
  EXPECT_EQ(sa["session_id"], "aaaa000000000001");
  EXPECT_EQ(sb["session_id"], "bbbb000000000002");
  EXPECT_EQ(sa["live"], true);
  EXPECT_EQ(sb["live"], true);
  EXPECT_DOUBLE_EQ(sa["last_status_age_s"].get<double>(), 0.5);
  EXPECT_EQ(sa["samples_fused"], 3);
  EXPECT_EQ(sb["samples_foreign"], 11);
  EXPECT_EQ(sa["samples_foreign"], 7);
  EXPECT_EQ(sb["map_caught_up"], true);
}

TEST(MapFeedShards, CaughtUpOnlyWhenEveryLiveShardIsAndEachShardsBacklogShows) {
  Gateway g;
  Shard a{0, 2, 0x11, ChunkKey{0, 0}};
  Shard b{1, 2, 0x22, ChunkKey{1, 0}};
  ASSERT_TRUE(g.feed.onMapUpdate(a.delta()).ok());
  const msg::MapUpdate b1 = b.delta();
  const msg::MapUpdate b2 = b.delta();  // written by shard 1, not applied yet
  ASSERT_TRUE(g.feed.onMapUpdate(b1).ok());
  const int64_t t0 = 10 * kSecondNs;
  g.feed.onFusionStatus(a.status(), t0);
  g.feed.onFusionStatus(b.status(), t0);
  nlohmann::json st = g.status(t0);
  EXPECT_EQ(st["map_caught_up"], false) << st.dump();
  EXPECT_EQ(st["map_updates_behind"], 1) << st.dump();
  EXPECT_EQ(ShardEntry(st, "fusion-0-of-2")["map_caught_up"], true) << st.dump();
  EXPECT_EQ(ShardEntry(st, "fusion-1-of-2")["map_updates_behind"], 1) << st.dump();
  ASSERT_TRUE(g.feed.onMapUpdate(b2).ok());
  st = g.status(t0);
  EXPECT_EQ(st["map_caught_up"], true) << st.dump();
}

TEST(MapFeedShards, ASilentShardIsNotLiveAndNoLongerHoldsBackCatchingUp) {
  Gateway g;
  Shard a{0, 2, 0x11, ChunkKey{0, 0}};
  Shard b{1, 2, 0x22, ChunkKey{1, 0}};
  ASSERT_TRUE(g.feed.onMapUpdate(a.delta()).ok());
  (void)b.delta();  // shard 1 wrote a delta the gateway never got, then went silent
  const int64_t t0 = 10 * kSecondNs;
  g.feed.onFusionStatus(b.status(), t0);
  g.feed.onFusionStatus(a.status(), t0 + 4 * kSecondNs);
  const nlohmann::json st = g.status(t0 + 5 * kSecondNs);  // shard 1 last heard 5 s ago (> fusion_live_s, 3 s)
  EXPECT_EQ(ShardEntry(st, "fusion-0-of-2")["live"], true) << st.dump();
  EXPECT_EQ(ShardEntry(st, "fusion-1-of-2")["live"], false) << st.dump();
  EXPECT_DOUBLE_EQ(ShardEntry(st, "fusion-1-of-2")["last_status_age_s"].get<double>(), 5.0);
  EXPECT_EQ(ShardEntry(st, "fusion-1-of-2")["map_caught_up"], false) << st.dump();
  EXPECT_EQ(st["map_caught_up"], true) << st.dump();
}

// The top-level totals (and so /metrics' counters) are the live shard of the lowest
// index, whichever status came last: they do not jump between shards.
TEST(MapFeedShards, TheTopLevelTotalsStayTheLowestLiveShards) {
  Gateway g;
  Shard a{0, 2, 0x11, ChunkKey{0, 0}};
  Shard b{1, 2, 0x22, ChunkKey{1, 0}};
  for (int i = 0; i < 2; ++i) (void)a.delta();
  for (int i = 0; i < 5; ++i) (void)b.delta();
  const int64_t t0 = 10 * kSecondNs;
  g.feed.onFusionStatus(a.status(), t0);
  g.feed.onFusionStatus(b.status(), t0 + 1);
  EXPECT_EQ(g.status(t0 + 2)["samples_fused"], 2);
  g.feed.onFusionStatus(a.status(), t0 + 3);
  EXPECT_EQ(g.status(t0 + 4)["samples_fused"], 2);
  // Both silent: the newest heard (shard 0's).
  EXPECT_EQ(g.status(t0 + 3 + 4 * kSecondNs)["samples_fused"], 2);
  // Shard 0 silent, shard 1 live: shard 1's.
  g.feed.onFusionStatus(b.status(), t0 + 4 * kSecondNs);
  EXPECT_EQ(g.status(t0 + 5 * kSecondNs)["samples_fused"], 5);
}

// A new session of a shard already seeding (that shard restarted) is a restart: its
// absolute chunks know less than the map, so seeding ends, as for an unsharded fusion.
// So does a shard's delta that no status names within shard_status_wait_s.
TEST(MapFeedShards, ARestartedShardOrAnUnannouncedSessionEndsSeeding) {
  {
    Gateway g;
    Shard a{0, 2, 0x11, ChunkKey{0, 0}};
    Shard a_again{0, 2, 0x33, ChunkKey{0, 0}};
    g.feed.onFusionStatus(a.status(), 0);
    ASSERT_TRUE(g.feed.onMapUpdate(a.delta()).ok());
    g.feed.onFusionStatus(a_again.status(), kSecondNs);
    ASSERT_TRUE(g.feed.onMapUpdate(a_again.delta()).ok());
    EXPECT_FALSE(g.map.seeding());
    // One entry per fusion_id: the restarted shard replaces its old session.
    const nlohmann::json st = g.status(kSecondNs);
    ASSERT_EQ(st["fusion_shards"].size(), 1u) << st.dump();
    EXPECT_EQ(st["fusion_shards"][0]["session_id"], "0000000000000033");
  }
  {
    Gateway g;
    Shard a{0, 2, 0x11, ChunkKey{0, 0}};
    Shard b{1, 2, 0x22, ChunkKey{1, 0}};
    g.feed.onFusionStatus(a.status(), 0);
    ASSERT_TRUE(g.feed.onMapUpdate(a.delta(), 0).ok());
    EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), kSecondNs), ApplyOutcome::kHeld);  // no status of b yet
    EXPECT_TRUE(g.map.seeding());
    EXPECT_FALSE(g.holds(b, 1));
    g.status(kSecondNs + MapFeedOptions{}.shard_status_wait_s * kSecondNs - 1);  // not yet
    EXPECT_TRUE(g.map.seeding());
    EXPECT_EQ(g.feed.held(), 1u);
    const nlohmann::json st = g.status(kSecondNs + static_cast<int64_t>(MapFeedOptions{}.shard_status_wait_s * kSecondNs));
    EXPECT_FALSE(g.map.seeding());
    EXPECT_TRUE(g.holds(b, 1));
    EXPECT_EQ(g.feed.held(), 0u);
    EXPECT_EQ(st["map_updates_held"], 1) << st.dump();
  }
  {
    // Two unsharded fusions (count 1) are never peers.
    Gateway g;
    Shard a{0, 1, 0x11, ChunkKey{0, 0}};
    Shard b{0, 1, 0x22, ChunkKey{1, 0}};
    msg::FusionStatus sb = b.status();
    sb.fusion_id("other");
    g.feed.onFusionStatus(a.status(), 0);
    g.feed.onFusionStatus(sb, 0);
    ASSERT_TRUE(g.feed.onMapUpdate(a.delta()).ok());
    ASSERT_TRUE(g.feed.onMapUpdate(b.delta()).ok());
    EXPECT_FALSE(g.map.seeding());
  }
}

// An unsharded fusion shows as the one shard of one.
// DDS keeps no order between tessera/fusion_status and tessera/map_update: a shard's
// first deltas may come before the status naming its session, or before the seeding
// shard's own status. They wait, in order, and the status makes them a concurrent
// shard's: seeding goes on, nothing is lost, nothing applied twice.
TEST(MapFeedShards, DeltasBeforeTheirShardsStatusWaitForItAndSeedingGoesOn) {
  Gateway g;
  Shard a{0, 2, 0x11, ChunkKey{0, 0}};
  Shard b{1, 2, 0x22, ChunkKey{1, 0}};
  const int64_t t0 = 50 * kSecondNs;
  // a's delta first of all, with no status at all: the first session seeds.
  ASSERT_EQ(*g.feed.onMapUpdate(a.delta(), t0), ApplyOutcome::kApplied);
  // b's, before any status: held, behind each other.
  EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), t0), ApplyOutcome::kHeld);
  EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), t0 + 1), ApplyOutcome::kHeld);
  // b's status, but the seeding session a has none yet: still held.
  g.feed.onFusionStatus(b.status(), t0 + 2);
  EXPECT_EQ(g.feed.held(), 2u);
  EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), t0 + 3), ApplyOutcome::kHeld) << "in order behind the held ones";
  // a's status: b is a's concurrent shard; its three deltas are applied in order.
  g.feed.onFusionStatus(a.status(), t0 + 4);
  EXPECT_EQ(g.feed.held(), 0u);
  EXPECT_TRUE(g.map.seeding());
  EXPECT_TRUE(g.holds(a, 1));
  EXPECT_TRUE(g.holds(b, 3));
  ASSERT_EQ(*g.feed.onMapUpdate(b.delta(), t0 + 5), ApplyOutcome::kApplied);
  const nlohmann::json st = g.status(t0 + 6);
  EXPECT_EQ(st["map"]["sequence_gaps"], 0) << st.dump();
  EXPECT_EQ(st["map"]["duplicates"], 0) << st.dump();
  EXPECT_EQ(st["map_updates_held"], 3) << st.dump();
  EXPECT_EQ(g.map.sessions().size(), 2u);
}

// A restarted shard (a new session with a seeding shard's index): its status ends
// seeding, so its absolute chunk, whichever of its chunk and its first delta comes
// first, is not taken and then added to by that delta. Both orders give the map the
// old value plus the new session's delta.
TEST(MapFeedShards, ARestartedShardsStatusEndsSeedingBeforeItsChunksCanBeTaken) {
  for (const bool chunk_first : {true, false}) {
    Gateway g;
    Shard a{0, 2, 0x11, ChunkKey{0, 0}};
    Shard b{1, 2, 0x22, ChunkKey{1, 0}};
    Shard b_again{1, 2, 0x33, ChunkKey{2, 0}};  // a chunk nobody wrote before
    g.feed.onFusionStatus(a.status(), 0);
    g.feed.onFusionStatus(b.status(), 0);
    ASSERT_EQ(*g.feed.onMapUpdate(a.delta(), 0), ApplyOutcome::kApplied);
    ASSERT_EQ(*g.feed.onMapUpdate(b.delta(), 0), ApplyOutcome::kApplied);
    ASSERT_TRUE(g.map.seeding());
    g.feed.onFusionStatus(b_again.status(), kSecondNs);
    EXPECT_FALSE(g.map.seeding()) << "the restart is known from its status";
    // What the restarted shard fused since: 2.0 in cell 1 of a new chunk, as its
    // absolute chunk and as its first delta, from unknown.
    std::vector<float> absolute(ChunkDelta::kCells, NAN);
    absolute[1] = 2.0f;
    MapUpdate u;
    u.session_id = b_again.session;
    u.sequence = 1;
    u.stamp_ns = 1'700'000'000'000'000'000;
    u.cell_m = 0.05;
    u.clamp_log_odds = 7.0f;
    ChunkDelta d;
    d.key = b_again.chunk;
    d.revision = 1;
    d.previous_revision = 0;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    d.delta[1] = 2.0f;
    u.chunks.push_back(std::move(d));
    msg::MapUpdate delta;
    EncodeMapUpdate(u, delta);
    if (chunk_first) {
      EXPECT_FALSE(g.map.seedChunk(b_again.chunk, 1, absolute.data()));
    }
    ASSERT_TRUE(g.feed.onMapUpdate(delta, kSecondNs).ok());
    if (!chunk_first) {
      EXPECT_FALSE(g.map.seedChunk(b_again.chunk, 1, absolute.data()));
    }
    // Taking the chunk and then adding the delta gave 4.0.
    EXPECT_NEAR(g.map.cell(2 * 64 + 1, 0), 2.0f, 1e-3f) << (chunk_first ? "chunk first" : "delta first");
  }
}

// Held deltas are applied, none lost, when the gateway stops or too many wait.
TEST(MapFeedShards, HeldDeltasAreAppliedAtStopAndBeyondTheBound) {
  {
    Gateway g;
    Shard a{0, 2, 0x11, ChunkKey{0, 0}};
    Shard b{1, 2, 0x22, ChunkKey{1, 0}};
    g.feed.onFusionStatus(a.status(), 0);
    ASSERT_TRUE(g.feed.onMapUpdate(a.delta(), 0).ok());
    EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), 0), ApplyOutcome::kHeld);
    g.feed.releaseAllHeld(1);
    EXPECT_TRUE(g.holds(b, 1));
    EXPECT_EQ(g.feed.held(), 0u);
  }
  {
    Gateway g;
    Shard a{0, 2, 0x11, ChunkKey{0, 0}};
    Shard b{1, 2, 0x22, ChunkKey{1, 0}};
    g.feed.onFusionStatus(a.status(), 0);
    ASSERT_TRUE(g.feed.onMapUpdate(a.delta(), 0).ok());
    for (size_t i = 0; i < MapFeed::kMaxHeld; ++i) ASSERT_EQ(*g.feed.onMapUpdate(b.delta(), 0), ApplyOutcome::kHeld);
    EXPECT_EQ(g.feed.held(), MapFeed::kMaxHeld);
    // One more: the held ones go first (ending seeding, as no status came), then it.
    EXPECT_EQ(*g.feed.onMapUpdate(b.delta(), 0), ApplyOutcome::kApplied);
    EXPECT_EQ(g.feed.held(), 0u);
    EXPECT_FALSE(g.map.seeding());
    EXPECT_EQ(g.map.sessions().size(), 2u);
    EXPECT_EQ(g.status(0)["map"]["sequence_gaps"], 0);
  }
}

TEST(MapFeedShards, AnUnshardedFusionIsShardZeroOfOne) {
  Gateway g;
  msg::FusionStatus s;
  s.fusion_id("fusion");
  s.session_id(5);
  s.shard_count(1);
  g.feed.onFusionStatus(s, 0);
  const nlohmann::json st = g.status(0);
  ASSERT_EQ(st["fusion_shards"].size(), 1u) << st.dump();
  EXPECT_EQ(st["fusion_shards"][0]["shard"], 0);
  EXPECT_EQ(st["fusion_shards"][0]["count"], 1);
  EXPECT_EQ(st["fusion_shards"][0]["live"], true);
}

}  // namespace
}  // namespace tessera
