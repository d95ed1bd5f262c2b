// Fusion split by region, end to end: two `tessera fusion --shard I/2` processes, a
// simulated laser and a gateway on one loopback domain. The gateway's map takes both
// shards' deltas (each shard's session applied, no gaps), and /api/status lists both
// shards live with their own counters.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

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
  TesseraProcess laser("laser", {"laser", "--source", "sim", "--sensor-id", "sim", "--rate-hz", "5", "--domain", d},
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

}  // namespace
}  // namespace tessera
