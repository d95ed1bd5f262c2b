// /map.yaml, /map.pgm, /map.png: the map_server pair, levels, the size limit
// (gateway/http/ExportEndpoint.h).
#include <gtest/gtest.h>

#include <cstdint>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

// map_server's trinary reading of a pgm pixel: 'o', 'f' or 'u'.
char Trinary(uint8_t px) {
  const double occ = (255.0 - px) / 255.0;
  return occ > 0.65 ? 'o' : occ < 0.196 ? 'f' : 'u';
}

TEST_F(HttpServerTest, ExportsMapServerPairAndPng) {
  const Reply yaml = Get(port, "/map.yaml");
  ASSERT_EQ(yaml.status, 200) << yaml.body;
  EXPECT_NE(yaml.body.find("image: map.pgm\n"), std::string::npos) << yaml.body;
  EXPECT_NE(yaml.body.find("resolution: 0.05\n"), std::string::npos) << yaml.body;
  EXPECT_NE(yaml.body.find("origin: [0.05, 0.1, 0.0]\n"), std::string::npos) << yaml.body;  // cell (1, 2)
  EXPECT_NE(yaml.body.find("occupied_thresh: 0.65\n"), std::string::npos);
  EXPECT_NE(yaml.body.find("free_thresh: 0.196\n"), std::string::npos);
  EXPECT_NE(yaml.body.find("negate: 0\n"), std::string::npos);
  const Reply pgm = Get(port, "/map.pgm");
  ASSERT_EQ(pgm.status, 200);
  EXPECT_EQ(pgm.header("X-Map-Version"), yaml.header("X-Map-Version"));
  // Bounds [1, 4) x [2, 5): 3 x 3; cell (1, 2) free (bottom-left), (3, 4) occupied (top-right).
  ASSERT_EQ(pgm.body.rfind("P5\n", 0), 0u);
  const std::string raster = pgm.body.substr(pgm.body.size() - 9);
  EXPECT_NE(pgm.body.find("\n3 3\n255\n"), std::string::npos);
  EXPECT_EQ(Trinary(static_cast<uint8_t>(raster[6])), 'f');
  EXPECT_EQ(Trinary(static_cast<uint8_t>(raster[2])), 'o');
  EXPECT_EQ(Trinary(static_cast<uint8_t>(raster[4])), 'u');
  const Reply png = Get(port, "/map.png");
  ASSERT_EQ(png.status, 200);
  EXPECT_TRUE(IsPng(png.body));
  EXPECT_EQ(Get(port, "/map.pgm?level=1").status, 200);
  EXPECT_EQ(Get(port, "/map.pgm?level=40").status, 200);
  for (const char* bad : {"/map.pgm?level=41", "/map.pgm?level=-1", "/map.pgm?level=x", "/map.yaml?level="})
    EXPECT_EQ(Get(port, bad).status, 400) << bad;
  // map.tar: map.yaml then map.pgm, the same bytes as the two apart.
  const Reply tar = Get(port, "/map.tar");
  ASSERT_EQ(tar.status, 200);
  EXPECT_EQ(tar.header("Content-Type"), "application/x-tar");
  ASSERT_GT(tar.body.size(), 2048u);
  EXPECT_EQ(tar.body.substr(0, 9), std::string("map.yaml\0", 9));
  const size_t yaml_size = std::stoul(tar.body.substr(124, 11), nullptr, 8);
  EXPECT_EQ(tar.body.substr(512, yaml_size), yaml.body);
  const size_t pgm_header = 512 + (yaml_size + 511) / 512 * 512;
  EXPECT_EQ(tar.body.substr(pgm_header, 8), std::string("map.pgm\0", 8));
  const size_t pgm_size = std::stoul(tar.body.substr(pgm_header + 124, 11), nullptr, 8);
  EXPECT_EQ(tar.body.substr(pgm_header + 512, pgm_size), pgm.body);
  EXPECT_EQ(server->counters().exports, 6u);
}

// ?reduce= on exports and tiles: walls first by default, the mean on request, and
// anything else refused. A wall one cell thick in 8 x 8 free cells: at level 3 the
// mean calls its block free, walls first occupied.
TEST(HttpServer, CoarseLevelsKeepWallsUnlessTheMeanIsAsked) {
  WorldGridMapSource source(0.05);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) source.add(x, y, y == 3 ? 4.0f : -3.0f, 7.0f);
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  auto pixel = [&](const std::string& path) -> char {
    const Reply r = Get(port, path);
    EXPECT_EQ(r.status, 200) << path << ": " << r.body;
    EXPECT_NE(r.body.find("\n1 1\n255\n"), std::string::npos) << path;  // one block
    return r.body.empty() ? '?' : Trinary(static_cast<uint8_t>(r.body.back()));
  };
  EXPECT_EQ(pixel("/map.pgm?level=3"), 'o');
  EXPECT_EQ(pixel("/map.pgm?level=3&reduce=max"), 'o');
  EXPECT_EQ(pixel("/map.pgm?level=3&reduce=mean"), 'f');
  for (const char* bad : {"/map.pgm?reduce=min", "/map.png?reduce=", "/tiles/0/0/0.png?reduce=MAX"}) {
    const Reply r = Get(port, bad);
    EXPECT_EQ(r.status, 400) << bad;
    EXPECT_NE(r.body.find("reduce"), std::string::npos) << r.body;
  }
  // Tiles: a cell 300 cells away makes zoom 0 level 1 (2 x 2 cells a pixel), where
  // the wall's blocks are half wall: their mean is grey, walls first occupied. The two
  // tiles differ, and each is cached apart.
  source.add(300, 0, -3.0f, 7.0f);
  const Reply walls = Get(port, "/tiles/0/0/0.png"), mean = Get(port, "/tiles/0/0/0.png?reduce=mean");
  ASSERT_EQ(walls.status, 200);
  ASSERT_EQ(mean.status, 200);
  EXPECT_TRUE(walls.body != mean.body);
  EXPECT_TRUE(Get(port, "/tiles/0/0/0.png?reduce=max").body == walls.body);
  EXPECT_TRUE(Get(port, "/tiles/0/0/0.png?reduce=mean").body == mean.body);
}

TEST(HttpServer, ExportAboveTheLimitIs413) {
  FakeSource source;
  HttpServerOptions o;
  o.max_export_cells = 8;  // the map is 3 x 3
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const Reply r = Get(server->port(), "/map.pgm");
  EXPECT_EQ(r.status, 413);
  EXPECT_NE(r.body.find("limit"), std::string::npos) << r.body;
  EXPECT_EQ(Get(server->port(), "/map.pgm?level=1").status, 200);  // 2 x 2 blocks
  EXPECT_EQ(server->counters().too_large, 1u);
}

}  // namespace
}  // namespace tessera
