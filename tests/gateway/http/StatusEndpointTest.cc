// /api/status: the server's fields and the source's merged in (gateway/http/StatusEndpoint.h).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "gateway/http/StatusEndpoint.h"
#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

TEST_F(HttpServerTest, StatusJson) {
  ASSERT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
  ASSERT_EQ(Get(port, "/tiles/x/0/0.png").status, 400);
  const Reply r = Get(port, "/api/status");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "application/json");
  const nlohmann::json j = nlohmann::json::parse(r.body, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(j.is_discarded()) << r.body;
  const auto& gw = j.at("gateway");
  EXPECT_EQ(gw.at("tiles_served"), 1);
  EXPECT_EQ(gw.at("bad_requests"), 1);
  EXPECT_EQ(gw.at("not_found"), 0);
  EXPECT_EQ(gw.at("requests"), 3);  // this one included
  EXPECT_GE(gw.at("uptime_s").get<double>(), 0.0);
  const auto& py = j.at("pyramid");
  EXPECT_EQ(py.at("max_zoom"), 0);
  EXPECT_EQ(py.at("tile_px"), 256);
  EXPECT_DOUBLE_EQ(py.at("cell_m").get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(py.at("origin_m")[0].get<double>(), 1 * 0.05);
  EXPECT_DOUBLE_EQ(py.at("origin_m")[1].get<double>(), 5 * 0.05);
  EXPECT_DOUBLE_EQ(py.at("size_m").get<double>(), 256 * 0.05);
  const auto& map = j.at("map");
  EXPECT_EQ(map.at("version"), 2);        // the server's value stands
  EXPECT_EQ(map.at("samples_fused"), 5);  // the source's field joins
  ASSERT_EQ(map.at("bounds_m").size(), 4u);
  EXPECT_DOUBLE_EQ(map.at("bounds_m")[0].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(map.at("bounds_m")[3].get<double>(), 0.25);
  EXPECT_TRUE(j.at("tile_cache").contains("hits"));
  EXPECT_EQ(j.at("websocket").at("clients"), 0);
  EXPECT_EQ(j.at("sensors").at("seen"), 2);  // the source's top-level key
}

TEST(StatusAges, EveryWallClockStampGetsItsAgeBesideIt) {
  const int64_t now = 1'700'000'010'000'000'000;
  nlohmann::json j = {{"last_update_ns", 1'700'000'009'500'000'000},
                      {"sensors", {{{"last_sample_ns", 1'700'000'000'000'000'000}, {"last_stamp_ns", 0}}}},
                      {"map", {{"last_save", {{"unix_ns", 1'700'000'008'000'000'000}}}}},
                      {"duration_ns", 1'500'000},  // not a stamp: no age
                      {"x_ns", "text"},
                      {"kept_ns", 1'700'000'009'000'000'000},
                      {"kept_age_s", "mine"}};
  http::AddStampAges(j, now);
  EXPECT_DOUBLE_EQ(j["last_update_age_s"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["sensors"][0]["last_sample_age_s"].get<double>(), 10.0);
  EXPECT_TRUE(j["sensors"][0]["last_stamp_age_s"].is_null());  // never
  EXPECT_DOUBLE_EQ(j["map"]["last_save"]["unix_age_s"].get<double>(), 2.0);
  EXPECT_FALSE(j.contains("duration_age_s"));
  EXPECT_FALSE(j.contains("x_age_s"));
  EXPECT_EQ(j["kept_age_s"], "mine");
  EXPECT_EQ(j["last_update_ns"], 1'700'000'009'500'000'000);  // the stamps stay
}

TEST(StatusAges, PrettyIsAFlagOfTheQuery) {
  EXPECT_TRUE(http::PrettyParam("pretty"));
  EXPECT_TRUE(http::PrettyParam("token=x&pretty=1"));
  EXPECT_TRUE(http::PrettyParam("pretty=true&token=x"));
  EXPECT_FALSE(http::PrettyParam(""));
  EXPECT_FALSE(http::PrettyParam("pretty=0"));
  EXPECT_FALSE(http::PrettyParam("pretty=false"));
  EXPECT_FALSE(http::PrettyParam("notpretty"));
}

TEST_F(HttpServerTest, StatusIsPrettyOnRequestWithAgesBesideStamps) {
  source.setStatus({{"last_update_ns", 1'700'000'000'000'000'000}, {"sensors", {{"seen", 2}}}});
  const Reply compact = Get(port, "/api/status");
  const Reply pretty = Get(port, "/api/status?pretty");
  ASSERT_EQ(compact.status, 200);
  ASSERT_EQ(pretty.status, 200);
  EXPECT_EQ(compact.body.find('\n'), std::string::npos);
  EXPECT_NE(pretty.body.find("\n  \"gateway\": {\n"), std::string::npos) << pretty.body.substr(0, 200);
  const nlohmann::json j = nlohmann::json::parse(pretty.body);
  EXPECT_GT(j.at("last_update_age_s").get<double>(), 0.0);  // the source's stamp, aged by the server
}

}  // namespace
}  // namespace tessera
