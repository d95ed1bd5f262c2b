// /metrics: Prometheus text that parses, and counters that move (gateway/http/MetricsEndpoint.h).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>
#include <sstream>
#include <string>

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

}  // namespace
}  // namespace tessera
