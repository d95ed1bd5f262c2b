// /metrics: Prometheus text that parses, and counters that move (gateway/http/MetricsEndpoint.h).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "core/Clock.h"
#include "core/MapUpdate.h"
#include "gateway/WorldMap.h"
#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

// Parses Prometheus text: every line a comment (# HELP / # TYPE) or
// name{labels} value; returns the samples by "name{labels}".
std::map<std::string, double> ParseMetrics(const std::string& text, bool* ok) {
  static const std::regex kSample(R"(^([a-zA-Z_:][a-zA-Z0-9_:]*(\{[a-zA-Z_][a-zA-Z0-9_]*="[^"]*"(,[a-zA-Z_][a-zA-Z0-9_]*="[^"]*")*\})?) ([-+0-9.eE]+|\+Inf|NaN)$)");
  static const std::regex kComment(R"(^# (HELP|TYPE) [a-zA-Z_:][a-zA-Z0-9_:]* .*$)");
  std::map<std::string, double> out;
  *ok = true;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_match(line, m, kSample)) {
      out[m[1].str()] = m[4].str() == "+Inf" ? INFINITY : std::stod(m[4].str());
    } else if (!std::regex_match(line, kComment)) {
      ADD_FAILURE() << "not Prometheus text: '" << line << "'";
      *ok = false;
    }
  }
  return out;
}

TEST_F(HttpServerTest, MetricsParseAndCountersMove) {
  source.setStatus({{"samples_received", 7}, {"fusion", {{"samples_fused", 5}, {"samples_dropped", 1}}}});
  bool ok = false;
  const Reply m0 = Get(port, "/metrics");
  ASSERT_EQ(m0.status, 200);
  EXPECT_EQ(m0.header("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  auto a = ParseMetrics(m0.body, &ok);
  ASSERT_TRUE(ok);
  EXPECT_EQ(a.at("tessera_samples_received_total"), 7);
  EXPECT_EQ(a.at("tessera_samples_fused_total"), 5);
  EXPECT_EQ(a.at("tessera_samples_dropped_total"), 1);
  EXPECT_EQ(a.count("tessera_samples_rejected_total"), 0u);  // the source has none
  ASSERT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
  ASSERT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
  ASSERT_EQ(Get(port, "/tiles/9/0/0.png").status, 404);
  auto b = ParseMetrics(Get(port, "/metrics").body, &ok);
  ASSERT_TRUE(ok);
  EXPECT_EQ(b.at("tessera_tiles_served_total") - a.at("tessera_tiles_served_total"), 2);
  EXPECT_EQ(b.at("tessera_http_requests_total{code=\"200\"}") - a.at("tessera_http_requests_total{code=\"200\"}"), 3);
  EXPECT_EQ(b.at("tessera_http_requests_total{code=\"404\"}"), 1);
  EXPECT_EQ(b.at("tessera_tile_cache_hits_total"), 1);
  EXPECT_EQ(b.at("tessera_tile_cache_misses_total"), 1);
  EXPECT_EQ(b.at("tessera_websocket_clients"), 0);
  const double count = b.at("tessera_http_request_duration_seconds_count");
  EXPECT_EQ(count - a.at("tessera_http_request_duration_seconds_count"), 4);  // 3 + the first /metrics
  EXPECT_EQ(b.at("tessera_http_request_duration_seconds_bucket{le=\"+Inf\"}"), count);
  EXPECT_LE(b.at("tessera_http_request_duration_seconds_bucket{le=\"0.001\"}"), count);
}

// Each sensor's source counters (its "source" object in the status, gateway/MapFeed.cc)
// become per-sensor series, the sensor id an escaped label; a sensor without one, or a
// status whose sensors are no array, adds none.
TEST_F(HttpServerTest, MetricsCarryEachSensorsSourceCounters) {
  const nlohmann::json source = {{"kind", "ros2"},          {"pose_source", "tf"},  {"readings_received", 40},
                                 {"readings_published", 2}, {"readings_rejected", 1}, {"no_transform", 37},
                                 {"tilted", 4},             {"late", 3},            {"no_camera_info", 5},
                                 {"transform_seen", true},  {"newest_transform_age_s", 0.5}};
  nlohmann::json unseen = source;
  unseen["transform_seen"] = false;
  this->source.setStatus({{"sensors",
                           {{{"sensor_id", "front"}, {"source", source}},
                            {{"sensor_id", "back\\slash"}, {"source", unseen}},
                            {{"sensor_id", "models-only"}, {"source", nullptr}}}}});
  bool ok = false;
  const auto m = ParseMetrics(Get(port, "/metrics").body, &ok);
  ASSERT_TRUE(ok);
  const std::string front = "{sensor=\"front\"}";
  EXPECT_EQ(m.at("tessera_sensor_source_readings_received_total" + front), 40);
  EXPECT_EQ(m.at("tessera_sensor_source_readings_published_total" + front), 2);
  EXPECT_EQ(m.at("tessera_sensor_source_readings_rejected_total" + front), 1);
  EXPECT_EQ(m.at("tessera_sensor_source_no_transform_total" + front), 37);
  EXPECT_EQ(m.at("tessera_sensor_source_tilted_total" + front), 4);
  EXPECT_EQ(m.at("tessera_sensor_source_late_total" + front), 3);
  EXPECT_EQ(m.at("tessera_sensor_source_no_camera_info_total" + front), 5);
  EXPECT_EQ(m.at("tessera_sensor_source_transform_age_seconds" + front), 0.5);
  const std::string back = "{sensor=\"back\\\\slash\"}";  // the backslash escaped
  EXPECT_EQ(m.at("tessera_sensor_source_no_transform_total" + back), 37);
  EXPECT_EQ(m.count("tessera_sensor_source_transform_age_seconds" + back), 0u);  // no transform yet
  for (const auto& [k, v] : m) EXPECT_EQ(k.find("models-only"), std::string::npos) << k;
}

// Fusion's per-sensor counters, its rejections by reason, queue depths and its
// latency and warp histograms (ms in the status, seconds here), from a status as
// gateway/MapFeed.cc writes it. A sensor never heard from has no age.
TEST_F(HttpServerTest, MetricsCarryFusionsSensorSeriesAndHistograms) {
  const nlohmann::json by_reason = {{"undecodable", 1}, {"invalid", 2}, {"out_of_order", 3}, {"other", 4}};
  this->source.setStatus(
      {{"queue_depth", 7},
       {"latency_histogram_ms", {{"bounds_ms", {1.0, 10.0}}, {"buckets", {1, 3, 4}}, {"sum_ms", 25.5}, {"count", 4}}},
       {"warp_histogram_ms", {{"bounds_ms", {1.0, 10.0}}, {"buckets", {2, 2, 2}}, {"sum_ms", 0.75}, {"count", 2}}},
       {"sensors",
        {{{"sensor_id", "front"},
          {"stale", true},
          {"samples_received", 20},
          {"samples_fused", 9},
          {"samples_dropped", 1},
          {"samples_rejected", 10},
          {"rejected_by_reason", by_reason},
          {"queue_depth", 5},
          {"last_sample_ns", 1},
          {"last_sample_age_s", 2.5}},
         {{"sensor_id", "rear"},
          {"stale", false},
          {"samples_received", 0},
          {"queue_depth", 2},
          {"last_sample_ns", 0}}}}});
  bool ok = false;
  const std::string body = Get(port, "/metrics").body;
  const auto m = ParseMetrics(body, &ok);
  ASSERT_TRUE(ok);
  const std::string front = "{sensor=\"front\"}", rear = "{sensor=\"rear\"}";
  EXPECT_EQ(m.at("tessera_sensor_stale" + front), 1);
  EXPECT_EQ(m.at("tessera_sensor_stale" + rear), 0);
  EXPECT_EQ(m.at("tessera_sensor_samples_received_total" + front), 20);
  EXPECT_EQ(m.at("tessera_sensor_samples_received_total" + rear), 0);
  EXPECT_EQ(m.at("tessera_sensor_samples_fused_total" + front), 9);
  EXPECT_EQ(m.at("tessera_sensor_samples_dropped_total" + front), 1);
  for (const auto& [reason, n] : by_reason.items())
    EXPECT_EQ(m.at("tessera_sensor_samples_rejected_total{sensor=\"front\",reason=\"" + reason + "\"}"),
              n.get<double>())
        << reason;
  EXPECT_EQ(m.at("tessera_sensor_queue_depth" + front), 5);
  EXPECT_EQ(m.at("tessera_sensor_queue_depth" + rear), 2);
  EXPECT_EQ(m.at("tessera_sensor_last_sample_age_seconds" + front), 2.5);
  EXPECT_EQ(m.count("tessera_sensor_last_sample_age_seconds" + rear), 0u);
  EXPECT_EQ(m.at("tessera_fusion_queue_depth"), 7);
  EXPECT_EQ(m.at("tessera_fusion_latency_seconds_bucket{le=\"0.001\"}"), 1);
  EXPECT_EQ(m.at("tessera_fusion_latency_seconds_bucket{le=\"0.01\"}"), 3);
  EXPECT_EQ(m.at("tessera_fusion_latency_seconds_bucket{le=\"+Inf\"}"), 4);
  EXPECT_DOUBLE_EQ(m.at("tessera_fusion_latency_seconds_sum"), 0.0255);
  EXPECT_EQ(m.at("tessera_fusion_latency_seconds_count"), 4);
  EXPECT_EQ(m.at("tessera_fusion_warp_seconds_bucket{le=\"+Inf\"}"), 2);
  EXPECT_DOUBLE_EQ(m.at("tessera_fusion_warp_seconds_sum"), 0.00075);
  EXPECT_EQ(m.at("tessera_fusion_warp_seconds_count"), 2);
  EXPECT_NE(body.find("# TYPE tessera_fusion_latency_seconds histogram\n"), std::string::npos);
  EXPECT_NE(body.find("# TYPE tessera_sensor_samples_rejected_total counter\n"), std::string::npos);
  EXPECT_NE(body.find("# TYPE tessera_sensor_stale gauge\n"), std::string::npos);
}

// The age from the arrival stamp when the status has no age beside it.
TEST_F(HttpServerTest, MetricsSensorAgeFromItsArrivalStamp) {
  this->source.setStatus(
      {{"sensors", {{{"sensor_id", "front"}, {"last_sample_ns", WallClockNs() - 3'000'000'000}}}}});
  bool ok = false;
  const auto m = ParseMetrics(Get(port, "/metrics").body, &ok);
  ASSERT_TRUE(ok);
  const double age = m.at("tessera_sensor_last_sample_age_seconds{sensor=\"front\"}");
  EXPECT_GE(age, 3.0);
  EXPECT_LT(age, 60.0);
}

// The world map's tree in /api/status (map.bytes_used, map.nodes, map.compactions) and
// in /metrics (tessera_map_wavelet_bytes, _nodes, _compactions_total), from the gateway's own map:
// both grow when a delta goes in, and the two routes agree.
TEST(MetricsEndpoint, TheWorldMapsTreeBytesAndNodesAreInStatusAndMetrics) {
  WorldMapOptions o;
  o.compact_interval_writes = 1;
  WorldMap map(o);
  auto server = StartOrDie(map);
  ASSERT_NE(server, nullptr);
  const auto read = [&](double* bytes, double* nodes) {
    const auto status = nlohmann::json::parse(Get(server->port(), "/api/status").body);
    bool ok = false;
    const auto m = ParseMetrics(Get(server->port(), "/metrics").body, &ok);
    ASSERT_TRUE(ok);
    ASSERT_TRUE(status["map"]["bytes_used"].is_number());
    ASSERT_TRUE(status["map"]["nodes"].is_number());
    *bytes = m.at("tessera_map_wavelet_bytes");
    *nodes = m.at("tessera_map_wavelet_nodes");
    EXPECT_EQ(*bytes, status["map"]["bytes_used"].get<double>());
    EXPECT_EQ(*nodes, status["map"]["nodes"].get<double>());
  };
  double bytes0 = 0, nodes0 = 0;
  read(&bytes0, &nodes0);
  MapUpdate u;
  u.session_id = 7;
  u.sequence = 1;
  u.cell_m = 0.05;
  ChunkDelta d;
  d.key = {1, -2};
  d.revision = 1;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  for (int i = 0; i < 64; ++i) d.delta[static_cast<size_t>(i * 65)] = 1.5f;  // a diagonal: many nodes
  u.chunks.push_back(d);
  ASSERT_TRUE(map.apply(u).ok());
  double bytes1 = 0, nodes1 = 0;
  read(&bytes1, &nodes1);
  EXPECT_GT(bytes1, bytes0);
  EXPECT_GT(nodes1, nodes0);
  EXPECT_EQ(bytes1, static_cast<double>(map.bytesUsed()));
  EXPECT_EQ(nodes1, static_cast<double>(map.nodeCount()));
  // The chunk saturated: pruned to one block, the freed slots are compacted away (the
  // map looks at every write here), and both routes count it.
  u.sequence = 2;
  d.delta.assign(ChunkDelta::kCells, 14.0f);
  u.chunks = {d};
  ASSERT_TRUE(map.apply(u).ok());
  const auto status = nlohmann::json::parse(Get(server->port(), "/api/status").body);
  bool ok = false;
  const auto m = ParseMetrics(Get(server->port(), "/metrics").body, &ok);
  ASSERT_TRUE(ok);
  ASSERT_GE(status["map"]["compactions"].get<double>(), 1.0);
  EXPECT_EQ(m.at("tessera_map_wavelet_compactions_total"), status["map"]["compactions"].get<double>());
  EXPECT_NEAR(m.at("tessera_map_wavelet_compaction_seconds_total"),
              status["map"]["compaction_ms_total"].get<double>() * 1e-3, 1e-9);
  EXPECT_EQ(m.at("tessera_map_wavelet_bytes"), static_cast<double>(map.bytesUsed()));
}

}  // namespace
}  // namespace tessera
