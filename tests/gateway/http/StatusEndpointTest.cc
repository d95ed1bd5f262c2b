// /api/status: the server's fields and the source's merged in (gateway/http/StatusEndpoint.h).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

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

}  // namespace
}  // namespace tessera
