// Fusion split by region, end to end: two `tessera fusion --shard I/2` processes, a
// simulated laser and a gateway on one loopback domain. The gateway's map takes both
// shards' deltas (each shard's session applied, no gaps), and /api/status lists both
// shards live with their own counters. The fault case: one shard SIGKILLed and
// restarted while the other goes on.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

using nlohmann::json;

class FusionShards : public IntegrationTest {
 protected:
  FusionShards() : IntegrationTest("fusion-shards") {}
  json Status(int port) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status != 200) return {};
    return json::parse(r.body, nullptr, false);
  }
};

// The simulated laser at the shards' status rate (5 Hz), on purpose: a shard's
// map_caught_up needs a status sent after the publication of every sample fused, and
// with the two timers in one phase a sample was fused just before every status, so a
// shard never showed caught up until fusion published what it fused before each
// status (FusionServiceTest.AStatusFollowsThePublicationOfEverythingFused).
constexpr const char* kLaserHz = "5";

// Each shard live, with a few fused samples, and the map caught up with its session
// (every delta it wrote applied).
bool BothShardsInTheMap(const json& st) {
  if (!st.is_object() || !st.contains("fusion_shards") || st["fusion_shards"].size() != 2) return false;
  std::set<std::string> applied;
  for (const json& s : st["map"]["sessions"])
    if (s["last_sequence"].get<uint64_t>() > 0) applied.insert(s["session_id"].get<std::string>());
  for (const json& s : st["fusion_shards"])
    if (!s["live"].get<bool>() || s["samples_fused"].get<uint64_t>() < 3 || !s["map_caught_up"].get<bool>() ||
        s["chunks_resident"].get<uint64_t>() == 0 || !applied.count(s["session_id"].get<std::string>()))
      return false;
  return true;
}

TEST_F(FusionShards, TwoShardsFeedOneGatewayMapAndBothShowLive) {
  const std::string& d = domain_;
  TesseraProcess gateway("gateway", {"gateway", "--domain", d, "--port", "0"}, dir_);
  const int port = GatewayPort(gateway);
  ASSERT_GT(port, 0) << "gateway printed no URL; stderr:\n" << gateway.err();
  TesseraProcess shard0("fusion0", {"fusion", "--domain", d, "--shard", "0/2", "--status-hz", "5"}, dir_);
  TesseraProcess shard1("fusion1", {"fusion", "--domain", d, "--shard", "1/2", "--status-hz", "5"}, dir_);
  TesseraProcess laser("laser", {"laser", "--source", "sim", "--sensor-id", "sim", "--rate-hz", kLaserHz, "--domain", d},
                       dir_);
  json st;
  const bool ok = WaitUntil(60.0, [&] {
    st = Status(port);
    if (BothShardsInTheMap(st)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a status at most every 200 ms
    return false;
  });
  ASSERT_TRUE(ok) << st.dump(1) << "\nshard 0:\n" << shard0.err() << "\nshard 1:\n" << shard1.err();
  EXPECT_EQ(st["map"]["sequence_gaps"], 0) << st.dump(1);
  EXPECT_GT(st["map"]["known_cells"].get<int64_t>(), 0);
  const json& shards = st["fusion_shards"];
  EXPECT_EQ(shards[0]["fusion_id"], "fusion-0-of-2");
  EXPECT_EQ(shards[1]["fusion_id"], "fusion-1-of-2");
  for (const json& s : shards) {
    std::printf("shard %d/2: received %llu, fused %llu, foreign %llu, chunks %llu\n", s["shard"].get<int>(),
                static_cast<unsigned long long>(s["samples_received"].get<uint64_t>()),
                static_cast<unsigned long long>(s["samples_fused"].get<uint64_t>()),
                static_cast<unsigned long long>(s["samples_foreign"].get<uint64_t>()),
                static_cast<unsigned long long>(s["chunks_resident"].get<uint64_t>()));
    EXPECT_EQ(s["count"], 2);
    // Both shards receive every model today; the sum of what each fused and skipped
    // is what it received.
    EXPECT_LE(s["samples_fused"].get<uint64_t>() + s["samples_foreign"].get<uint64_t>(),
              s["samples_received"].get<uint64_t>())
        << s.dump();
  }
  EXPECT_NE(shards[0]["session_id"], shards[1]["session_id"]);
  EXPECT_EQ(laser.stop(), 0) << laser.err();
  EXPECT_EQ(shard0.stop(), 0) << shard0.err();
  EXPECT_EQ(shard1.stop(), 0) << shard1.err();
  EXPECT_EQ(gateway.stop(), 0) << gateway.err();
}

// The shard owning chunk (cx, cy) for N shards, as docs/fusion.md ("Sharded fusion")
// specifies it (super-tiles of 8 x 8 chunks, SplitMix64's finaliser): written out
// here rather than linked, as any other implementation of the partition would.
int ShardOfChunk(int64_t cx, int64_t cy, int count) {
  const auto floor8 = [](int64_t c) { return static_cast<int32_t>(c >= 0 ? c / 8 : -((-c + 7) / 8)); };
  uint64_t z = (uint64_t{static_cast<uint32_t>(floor8(cx))} << 32) | uint64_t{static_cast<uint32_t>(floor8(cy))};
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z = z ^ (z >> 31);
  return static_cast<int>(z % static_cast<uint64_t>(count));
}

// The gateway's /map.pgm at level 0: its pixels by world cell. The origin is in the
// PGM's comment line (gateway/MapExport.h); row 0 is north.
struct Pgm {
  int64_t min_x = 0, min_y = 0, width = 0, height = 0;
  std::string pixels;
  // 0 occupied, 254 free, 205 unknown (also outside the raster).
  int at(int64_t ix, int64_t iy) const {
    const int64_t col = ix - min_x, row = height - 1 - (iy - min_y);
    if (col < 0 || col >= width || row < 0 || row >= height) return 205;
    return static_cast<unsigned char>(pixels[static_cast<size_t>(row * width + col)]);
  }
};

Pgm GetPgm(int port, double cell_m) {
  Pgm m;
  const HttpReply r = HttpGet(port, "/map.pgm");
  double ox = 0.0, oy = 0.0;
  long long w = 0, h = 0;
  const size_t origin = r.body.find("origin ");
  if (r.status != 200 || origin == std::string::npos ||
      std::sscanf(r.body.c_str() + origin, "origin %lf %lf", &ox, &oy) != 2)
    return m;
  const size_t eol = r.body.find('\n', origin);
  if (eol == std::string::npos || std::sscanf(r.body.c_str() + eol + 1, "%lld %lld", &w, &h) != 2) return m;
  const size_t data = r.body.find("255\n", eol + 1);
  if (data == std::string::npos || r.body.size() - (data + 4) != static_cast<size_t>(w * h)) return m;
  m.min_x = std::llround(ox / cell_m);
  m.min_y = std::llround(oy / cell_m);
  m.width = w;
  m.height = h;
  m.pixels = r.body.substr(data + 4);
  return m;
}

// Cells of shard `shard`'s chunks (of 2) classified free or occupied in `a`, of those
// how many `b` shows unknown, and the cells of those chunks whose pixel differs.
struct ShardCells {
  int64_t classified = 0, lost_in_b = 0, changed = 0;
};
ShardCells CompareShardCells(const Pgm& a, const Pgm& b, int shard) {
  ShardCells c;
  for (int64_t row = 0; row < a.height; ++row)
    for (int64_t col = 0; col < a.width; ++col) {
      const int64_t ix = a.min_x + col, iy = a.min_y + (a.height - 1 - row);
      const int64_t cx = ix >= 0 ? ix / 64 : -((-ix + 63) / 64), cy = iy >= 0 ? iy / 64 : -((-iy + 63) / 64);
      if (ShardOfChunk(cx, cy, 2) != shard) continue;
      c.changed += a.at(ix, iy) != b.at(ix, iy);
      if (a.at(ix, iy) == 205) continue;
      ++c.classified;
      c.lost_in_b += b.at(ix, iy) == 205;
    }
  return c;
}

// A Fast DDS profile with a 2 s participant lease (Fast DDS's default: 20 s), for
// every process of the fault case. A SIGKILLed shard's readers stay matched at the
// laser until its lease expires; until then the laser's reliable KEEP_ALL writer
// waits for the dead reader's acknowledgements, its writes time out once the 16
// models of history are unacknowledged, and no shard gets a model: with the default
// lease the live shard fuses nothing for about 20 s after the other one dies.
std::string WriteShortLeaseProfile(const fs::path& dir) {
  const fs::path file = dir / "short-lease.xml";
  std::FILE* f = std::fopen(file.c_str(), "w");
  if (f == nullptr) return {};
  std::fputs(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\"><profiles>\n"
      "  <participant profile_name=\"short-lease\" is_default_profile=\"true\"><rtps><builtin>\n"
      "    <discovery_config>\n"
      "      <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>\n"
      "      <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>\n"
      "    </discovery_config>\n"
      "  </builtin></rtps></participant>\n"
      "</profiles></dds>\n",
      f);
  return std::fclose(f) == 0 ? file.string() : std::string();
}

const json* Shard(const json& st, int index) {
  if (!st.is_object() || !st.contains("fusion_shards")) return nullptr;
  for (const json& s : st["fusion_shards"])
    if (s["shard"].get<int>() == index) return &s;
  return nullptr;
}
// The last sequence the map applied of `session_id` (0: none).
uint64_t AppliedSequence(const json& st, const std::string& session_id) {
  if (!st.is_object() || !st.contains("map")) return 0;
  for (const json& m : st["map"]["sessions"])
    if (m["session_id"] == session_id) return m["last_sequence"].get<uint64_t>();
  return 0;
}
uint64_t Fused(const json* s) { return s != nullptr ? s->value("samples_fused", uint64_t{0}) : 0; }
bool Live(const json* s) { return s != nullptr && s->value("live", false); }

// Shard 1 SIGKILLed while shard 0 fuses, then restarted.
//
// What a restarted shard recovers: nothing of its own grid. As a restarted unsharded
// fusion does, the new process starts from unknown in its chunks, with a new session
// (sequence from 1); the gateway keeps the map it holds, shard 1's chunks included,
// and adds the new session's deltas onto it (clamped, WorldMap::apply). For seeding
// (gateway/WorldMap.h, "Seeding"), the new session is not a concurrent shard of the
// seeding ones: the old shard 1 session is among them with the same index, so its
// first delta ends seeding for every shard, as a restart of unsharded fusion does
// (the new shard's absolute chunks know less than the map). Shard 0's deltas go on
// applying in its old session (no restart, no gap); with seeding ended, none of them
// are checked against chunk revisions any more, which changes nothing for a shard
// whose chain was unbroken.
TEST_F(FusionShards, KilledShardLeavesItsChunksInTheMapAndRejoinsAfterRestart) {
  const std::string& d = domain_;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string profile = WriteShortLeaseProfile(dir_);
  ASSERT_FALSE(profile.empty());
  TesseraProcess gateway("gateway", {"gateway", "--domain", d, "--profile", profile, "--port", "0"}, dir_);
  const int port = GatewayPort(gateway);
  ASSERT_GT(port, 0) << "gateway printed no URL; stderr:\n" << gateway.err();
  const std::vector<std::string> shard1_args = {"fusion",  "--domain", d,     "--profile",   profile,
                                                "--shard", "1/2",      "--status-hz", "5"};
  TesseraProcess shard0("fusion0", {"fusion", "--domain", d, "--profile", profile, "--shard", "0/2", "--status-hz", "5"},
                        dir_);
  auto shard1 = std::make_unique<TesseraProcess>("fusion1", shard1_args, dir_);
  TesseraProcess laser("laser",
                       {"laser", "--source", "sim", "--sensor-id", "sim", "--rate-hz", kLaserHz, "--domain", d, "--profile",
                        profile},
                       dir_);
  const auto poll = [&](json* st, const std::function<bool(const json&)>& done, double timeout_s) {
    return WaitUntil(timeout_s, [&] {
      *st = Status(port);
      if (done(*st)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return false;
    });
  };
  const auto logs = [&] {
    return "\nshard 0:\n" + shard0.err() + "\nshard 1:\n" + shard1->err() + "\nlaser:\n" + laser.err() +
           "\ngateway:\n" + gateway.err();
  };

  // Both shards fuse: the laser's field of view covers chunks of each.
  json st;
  ASSERT_TRUE(poll(&st, BothShardsInTheMap, 60.0)) << st.dump(1) << logs();
  const uint64_t fused0_start = Fused(Shard(st, 0)), fused1_start = Fused(Shard(st, 1));
  ASSERT_TRUE(poll(&st, [&](const json& s) {
    return BothShardsInTheMap(s) && Fused(Shard(s, 0)) > fused0_start && Fused(Shard(s, 1)) > fused1_start;
  }, 20.0)) << st.dump(1) << logs();
  // Each shard's status named its session before its deltas: seeding goes on across both.
  EXPECT_TRUE(st["map"]["seeding"].get<bool>()) << st["map"].dump(1);
  const std::string old_session1 = (*Shard(st, 1))["session_id"];
  const double cell_m = 0.05;  // fusion's and the gateway's default

  shard1->kill9();
  const auto t_kill = std::chrono::steady_clock::now();
  // The map as the killed shard left it: a /map.pgm once the last sequence of its
  // session has stood still for a second, between two statuses that still show it. A
  // delta it sent before it died can wait in the gateway's reader while the gateway
  // is busy (two statuses a few milliseconds apart missed one under ASan).
  Pgm before;
  uint64_t last_sequence1 = 0;
  auto still_since = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitUntil(15.0, [&] {
    const uint64_t now_applied = AppliedSequence(Status(port), old_session1);
    if (now_applied != last_sequence1 || now_applied == 0) {
      last_sequence1 = now_applied;
      still_since = std::chrono::steady_clock::now();
    } else if (SecondsSince(still_since) >= 1.0) {
      before = GetPgm(port, cell_m);
      if (AppliedSequence(Status(port), old_session1) == last_sequence1) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return false;
  })) << "the killed shard's applied sequence kept changing: " << last_sequence1;
  ASSERT_GT(before.width, 0) << "no /map.pgm";
  const ShardCells held = CompareShardCells(before, before, 1);
  ASSERT_GT(held.classified, 0) << "no classified cell in shard 1's chunks";
  // Not live within the live limit (3 s) and a status period or two; shard 0 still is.
  ASSERT_TRUE(poll(&st, [](const json& s) { return Shard(s, 1) != nullptr && !Live(Shard(s, 1)); }, 10.0))
      << st.dump(1);
  const double not_live_after_s = SecondsSince(t_kill);
  EXPECT_TRUE(Live(Shard(st, 0))) << st.dump(1);
  EXPECT_EQ(st["fusion_shards"].size(), 2u) << st.dump(1);
  // Shard 0 keeps fusing (once shard 1's lease of 2 s has expired at the laser: see
  // WriteShortLeaseProfile).
  const uint64_t fused0_at_down = Fused(Shard(st, 0));
  ASSERT_TRUE(poll(&st, [&](const json& s) { return Live(Shard(s, 0)) && Fused(Shard(s, 0)) >= fused0_at_down + 5; },
                   15.0))
      << "shard 0 stopped fusing after shard 1 was killed: " << st.dump(1) << logs();
  const double shard0_fused_on_after_s = SecondsSince(t_kill);
  EXPECT_FALSE(Live(Shard(st, 1))) << st.dump(1);
  // Shard 1's chunks stay in the map as it left them (shard 0 writes none of them),
  // and the gateway serves it.
  const Pgm down = GetPgm(port, cell_m);
  EXPECT_EQ(AppliedSequence(Status(port), old_session1), last_sequence1);
  const ShardCells kept = CompareShardCells(before, down, 1);
  EXPECT_EQ(kept.lost_in_b, 0) << "of " << kept.classified << " cells of shard 1's chunks";
  EXPECT_EQ(kept.changed, 0);
  EXPECT_EQ(HttpGet(port, "/tiles/0/0/0.png").status, 200);
  const json at_down = st;

  shard1 = std::make_unique<TesseraProcess>("fusion1-restarted", shard1_args, dir_);
  const auto t_restart = std::chrono::steady_clock::now();
  // Live again, a new session, fusing, its deltas in the map.
  std::string new_session1;
  ASSERT_TRUE(poll(&st, [&](const json& s) {
    const json* s1 = Shard(s, 1);
    if (!Live(s1) || (*s1)["session_id"] == old_session1 || Fused(s1) < 5 || !(*s1)["map_caught_up"].get<bool>())
      return false;
    new_session1 = (*s1)["session_id"];
    for (const json& m : s["map"]["sessions"])
      if (m["session_id"] == new_session1 && m["last_sequence"].get<uint64_t>() > 0) return true;
    return false;
  }, 30.0)) << st.dump(1) << logs();
  const double rejoined_after_s = SecondsSince(t_restart);
  EXPECT_TRUE(Live(Shard(st, 0))) << st.dump(1);
  EXPECT_GT(Fused(Shard(st, 0)), Fused(Shard(at_down, 0)));
  EXPECT_EQ(st["fusion_shards"].size(), 2u) << st.dump(1);  // one entry per fusion_id: the new status replaced the old
  const json& map = st["map"];
  EXPECT_GT(map["updates_applied"].get<uint64_t>(), at_down["map"]["updates_applied"].get<uint64_t>());
  EXPECT_EQ(map["updates_rejected"], 0) << map.dump(1);
  EXPECT_EQ(map["sequence_gaps"], 0) << map.dump(1);
  EXPECT_EQ(map["sessions"].size(), 3u) << map.dump(1);  // shard 0's, the killed shard 1's, the restarted one's
  // The restarted shard's session is not a concurrent shard of the seeding ones (the
  // old shard 1 had its index): seeding ended, as at a restart of unsharded fusion.
  EXPECT_FALSE(map["seeding"].get<bool>()) << map.dump(1);
  // What the killed shard had published is still there, under the new deltas: the
  // new evidence moves a few cells into the unknown band between the classes (at the
  // edges of what the laser sees), while a map that lost the old shard's chunks, or
  // took the new shard's values for them, would lose many.
  const Pgm after = GetPgm(port, cell_m);
  const ShardCells still = CompareShardCells(before, after, 1);
  EXPECT_LE(still.lost_in_b, still.classified / 100) << "of " << still.classified << " cells of shard 1's chunks";
  EXPECT_EQ(HttpGet(port, "/tiles/0/0/0.png").status, 200);
  std::printf(
      "shard 1 killed with %lld classified cells in its chunks; not live after %.1f s; shard 0 fused on after %.1f s; "
      "restarted shard 1 live with deltas applied after %.1f s (fused %llu); shard 1 cells after: %lld (%lld turned unknown); "
      "total %.1f s\n",
      static_cast<long long>(held.classified), not_live_after_s, shard0_fused_on_after_s, rejoined_after_s,
      static_cast<unsigned long long>(Fused(Shard(st, 1))), static_cast<long long>(CompareShardCells(after, after, 1).classified),
      static_cast<long long>(still.lost_in_b), SecondsSince(t0));
  EXPECT_EQ(laser.stop(), 0) << laser.err();
  EXPECT_EQ(shard0.stop(), 0) << shard0.err();
  EXPECT_EQ(shard1->stop(), 0) << shard1->err();
  EXPECT_EQ(gateway.stop(), 0) << gateway.err();
}

}  // namespace
}  // namespace tessera
