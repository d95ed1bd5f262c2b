// MapFeed's map_caught_up (gateway/MapFeed.cc): /api/status says the map holds
// everything fusion fused only when every fused sample is in a tessera/map_update
// written and the map has applied the last one written, in fusion's current session.
// The feed's rejections are the bad-input matrix's (tests/reliability).
#include <gtest/gtest.h>

#include "dds/MapUpdateCodec.h"
#include "gateway/MapFeed.h"
#include "gateway/WorldMap.h"

namespace tessera {
namespace {

constexpr uint64_t kSession = 0x0123'4567'89ab'cdefull;

msg::MapUpdate Wire(uint64_t sequence, uint64_t session = kSession) {
  MapUpdate u;
  u.session_id = session;
  u.sequence = sequence;
  u.stamp_ns = 1'700'000'000'000'000'000;
  u.cell_m = 0.05;
  u.clamp_log_odds = 7.0f;
  ChunkDelta d;
  d.key = ChunkKey{0, 0};
  d.revision = sequence;
  d.previous_revision = sequence - 1;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  d.delta[static_cast<size_t>(sequence)] = 0.5f;
  u.chunks.push_back(std::move(d));
  msg::MapUpdate m;
  EncodeMapUpdate(u, m);
  return m;
}

msg::FusionStatus StatusMessage(uint64_t session, uint64_t written, uint64_t fused, uint64_t fused_published) {
  msg::FusionStatus s;
  s.fusion_id("fusion");
  s.session_id(session);
  s.map_update_sequence(written);
  s.samples_fused(fused);
  s.samples_fused_published(fused_published);
  return s;
}

struct Gateway {
  WorldMap map{WorldMapOptions{}};
  MapFeed feed{map, MapFeedOptions{}};
  nlohmann::json status() {
    feed.publishStatus();
    return map.status();
  }
};

TEST(MapFeed, NotCaughtUpBeforeAnyFusionStatus) {
  Gateway g;
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(1)).ok());
  EXPECT_EQ(g.status()["map_caught_up"], false);
}

TEST(MapFeed, CaughtUpOnceTheLastWrittenUpdateIsApplied) {
  Gateway g;
  g.feed.onFusionStatus(StatusMessage(kSession, 2, 10, 10));
  nlohmann::json st = g.status();
  EXPECT_EQ(st["map_caught_up"], false) << st.dump();
  EXPECT_EQ(st["map_updates_behind"], 2) << st.dump();
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(1)).ok());
  st = g.status();
  EXPECT_EQ(st["map_caught_up"], false) << st.dump();
  EXPECT_EQ(st["map_updates_behind"], 1) << st.dump();
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(2)).ok());
  st = g.status();
  EXPECT_EQ(st["map_caught_up"], true) << st.dump();
  EXPECT_EQ(st["map_updates_behind"], 0) << st.dump();
}

TEST(MapFeed, NotCaughtUpWhileFusedSamplesAwaitPublication) {
  Gateway g;
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(1)).ok());
  g.feed.onFusionStatus(StatusMessage(kSession, 1, 12, 11));  // the 12th is not published yet
  EXPECT_EQ(g.status()["map_caught_up"], false);
  g.feed.onFusionStatus(StatusMessage(kSession, 1, 12, 12));  // published, with no change to the map
  EXPECT_EQ(g.status()["map_caught_up"], true);
}

TEST(MapFeed, AnotherSessionsUpdatesDoNotCount) {
  Gateway g;
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(1, kSession + 1)).ok());  // an earlier fusion process
  g.feed.onFusionStatus(StatusMessage(kSession, 1, 5, 5));
  nlohmann::json st = g.status();
  EXPECT_EQ(st["map_caught_up"], false) << st.dump();
  EXPECT_EQ(st["map_updates_behind"], 1) << st.dump();
  // A fusion that has written nothing yet (it fused nothing) is caught up with.
  g.feed.onFusionStatus(StatusMessage(kSession + 2, 0, 0, 0));
  EXPECT_EQ(g.status()["map_caught_up"], true);
}

// A sensor's source counters (tessera/source_status, carried in its SensorStat) show
// in /api/status as the sensor's "source" object; a sensor without one shows null.
TEST(MapFeed, ASensorsSourceCountersReachTheStatus) {
  Gateway g;
  msg::FusionStatus st = StatusMessage(kSession, 0, 0, 0);
  msg::SensorStat front;
  front.sensor_id("front");
  front.source_reported(true);
  front.source_kind("ros2");
  front.pose_source("tf");
  front.source_received_ns(1'700'000'000'000'000'000);
  front.source().readings_received(40);
  front.source().readings_published(2);
  front.source().readings_rejected(1);
  front.source().no_transform(37);
  front.source().tilted(4);
  front.source().late(3);
  front.source().no_camera_info(0);
  front.source().transform_seen(true);
  front.source().newest_transform_age_s(0.5);
  msg::SensorStat rear;
  rear.sensor_id("rear");
  st.sensors().push_back(front);
  st.sensors().push_back(rear);
  g.feed.onFusionStatus(st);
  const nlohmann::json j = g.status();
  ASSERT_EQ(j["sensors"].size(), 2u) << j.dump();
  const nlohmann::json& src = j["sensors"][0]["source"];
  ASSERT_TRUE(src.is_object()) << j.dump();
  EXPECT_EQ(src["kind"], "ros2");
  EXPECT_EQ(src["pose_source"], "tf");
  EXPECT_EQ(src["received_ns"], 1'700'000'000'000'000'000);
  EXPECT_EQ(src["readings_received"], 40);
  EXPECT_EQ(src["readings_published"], 2);
  EXPECT_EQ(src["readings_rejected"], 1);
  EXPECT_EQ(src["no_transform"], 37);
  EXPECT_EQ(src["tilted"], 4);
  EXPECT_EQ(src["late"], 3);
  EXPECT_EQ(src["no_camera_info"], 0);
  EXPECT_EQ(src["transform_seen"], true);
  EXPECT_EQ(src["newest_transform_age_s"], 0.5);
  EXPECT_TRUE(j["sensors"][1]["source"].is_null()) << j.dump();
}

// A sensor's counters and rejections by reason, fusion's queue depth and its latency
// and warp histograms reach /api/status (the series /metrics makes of them:
// gateway/http/MetricsEndpoint.cc); before fusion sends histograms they are null.
TEST(MapFeed, FusionsCountersByReasonAndHistogramsReachTheStatus) {
  Gateway g;
  msg::FusionStatus st = StatusMessage(kSession, 0, 0, 0);
  g.feed.onFusionStatus(st);
  nlohmann::json j = g.status();
  EXPECT_TRUE(j["latency_histogram_ms"].is_null()) << j.dump();
  EXPECT_TRUE(j["warp_histogram_ms"].is_null()) << j.dump();

  msg::SensorStat front;
  front.sensor_id("front");
  front.samples_received(20);
  front.samples_fused(9);
  front.samples_rejected(10);
  front.samples_rejected_undecodable(1);
  front.samples_rejected_invalid(2);
  front.samples_rejected_out_of_order(3);
  front.samples_rejected_other(4);
  front.queue_depth(6);
  st.sensors().push_back(front);
  st.queue_depth(6);
  st.histogram_bounds_ms({1.0, 10.0});
  st.latency_buckets({1, 3, 4});
  st.latency_sum_ms(25.5);
  st.latency_count(4);
  st.warp_buckets({2, 2, 2});
  st.warp_sum_ms(0.75);
  st.warp_count(2);
  g.feed.onFusionStatus(st);
  j = g.status();
  const nlohmann::json& s = j["sensors"][0];
  EXPECT_EQ(s["samples_received"], 20);
  EXPECT_EQ(s["samples_rejected"], 10);
  EXPECT_EQ(s["rejected_by_reason"],
            (nlohmann::json{{"undecodable", 1}, {"invalid", 2}, {"out_of_order", 3}, {"other", 4}}))
      << j.dump();
  EXPECT_EQ(j["queue_depth"], 6);
  EXPECT_EQ(j["latency_histogram_ms"],
            (nlohmann::json{{"bounds_ms", {1.0, 10.0}}, {"buckets", {1, 3, 4}}, {"sum_ms", 25.5}, {"count", 4}}))
      << j.dump();
  EXPECT_EQ(j["warp_histogram_ms"]["buckets"], (nlohmann::json{2, 2, 2}));
  EXPECT_EQ(j["warp_histogram_ms"]["sum_ms"], 0.75);
}

msg::SensorStat Posed(const std::string& id, int64_t received_ns, double x_m, double y_m, double yaw_rad) {
  msg::SensorStat s;
  s.sensor_id(id);
  s.last_received_ns(received_ns);
  s.pose_known(true);
  s.T_world_vehicle().x_m(x_m);
  s.T_world_vehicle().y_m(y_m);
  s.T_world_vehicle().yaw_rad(yaw_rad);
  s.T_world_sensor().x_m(x_m + 1.0);
  s.T_world_sensor().y_m(y_m);
  s.T_world_sensor().yaw_rad(yaw_rad);
  s.fov_first_angle_rad(-1.0);
  s.fov_span_rad(2.0);
  s.max_range_m(30.0);
  return s;
}

TEST(MapFeed, SensorsPosesAndTheirVehiclesReachTheStatus) {
  Gateway g;
  msg::FusionStatus st = StatusMessage(kSession, 0, 0, 0);
  st.stamp_ns(1'700'000'000'500'000'000);
  // Two sensors on one car a scan apart, one on a robot 40 m away, one never fused.
  st.sensors().push_back(Posed("car-front", 1'700'000'000'100'000'000, 5.0, 6.0, 0.5));
  st.sensors().push_back(Posed("car-rear", 1'700'000'000'200'000'000, 5.2, 6.0, 0.52));
  st.sensors().push_back(Posed("robot", 1'700'000'000'300'000'000, 45.0, 6.0, 0.0));
  msg::SensorStat quiet;
  quiet.sensor_id("quiet");
  st.sensors().push_back(quiet);
  g.feed.onFusionStatus(st);
  const nlohmann::json j = g.status();
  EXPECT_EQ(j["fusion_stamp_ns"], 1'700'000'000'500'000'000);
  const nlohmann::json& front = j["sensors"][0];
  EXPECT_EQ(front["vehicle_id"], "car-front");
  EXPECT_EQ(front["last_sample_ns"], 1'700'000'000'100'000'000);
  EXPECT_EQ(front["T_world_sensor"], (nlohmann::json{{"x_m", 6.0}, {"y_m", 6.0}, {"yaw_rad", 0.5}}));
  EXPECT_EQ(front["fov"], (nlohmann::json{{"first_angle_rad", -1.0}, {"span_rad", 2.0}, {"max_range_m", 30.0}}));
  EXPECT_EQ(j["sensors"][1]["vehicle_id"], "car-front");
  EXPECT_EQ(j["sensors"][2]["vehicle_id"], "robot");
  EXPECT_TRUE(j["sensors"][3]["vehicle_id"].is_null());
  EXPECT_TRUE(j["sensors"][3]["T_world_sensor"].is_null());
  EXPECT_TRUE(j["sensors"][3]["fov"].is_null());
  ASSERT_EQ(j["vehicles"].size(), 2u) << j.dump();
  const nlohmann::json& car = j["vehicles"][0];
  EXPECT_EQ(car["vehicle_id"], "car-front");
  EXPECT_EQ(car["sensors"], (nlohmann::json{"car-front", "car-rear"}));
  EXPECT_EQ(car["T_world_vehicle"]["x_m"], 5.2);  // the newest of its sensors'
  EXPECT_EQ(car["last_sample_ns"], 1'700'000'000'200'000'000);
  EXPECT_EQ(j["vehicles"][1]["sensors"], (nlohmann::json{"robot"}));
}

TEST(MapFeed, TheMapIsOneBlock) {
  Gateway g;
  ASSERT_TRUE(g.feed.onMapUpdate(Wire(1)));
  const nlohmann::json j = g.status();
  EXPECT_FALSE(j.contains("world_map")) << j.dump();
  EXPECT_EQ(j["map"]["version"], 1);
  EXPECT_EQ(j["map"]["updates_applied"], 1);
  EXPECT_EQ(j["map"]["known_cells"], 1);
  EXPECT_FALSE(j["map"].contains("observed_cells"));  // known_cells says it once
}

}  // namespace
}  // namespace tessera
