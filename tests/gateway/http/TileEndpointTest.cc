// /tiles: PNG tiles, malformed paths, the pyramid's extent, ETag revalidation and
// the tile cache (gateway/http/TileEndpoint.h).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

TEST_F(HttpServerTest, ServesTile) {
  const Reply r = Get(port, "/tiles/0/0/0.png");
  ASSERT_EQ(r.status, 200) << r.head;
  EXPECT_EQ(r.header("Content-Type"), "image/png");
  EXPECT_EQ(r.header("Cache-Control"), "no-cache");
  EXPECT_EQ(r.header("Content-Length"), std::to_string(r.body.size()));
  ASSERT_TRUE(IsPng(r.body));
  EXPECT_EQ(static_cast<uint8_t>(r.body[25]), 3) << "PNG_COLOR_TYPE_PALETTE";
  EXPECT_EQ(static_cast<uint8_t>(r.body[24]), 8) << "bit depth";
  // Cache-busting query strings are ignored.
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png?t=12345").status, 200);
  EXPECT_EQ(server->counters().tiles_served, 2u);
  EXPECT_EQ(server->counters().requests, 2u);
}

TEST_F(HttpServerTest, MalformedTilePathsAre400) {
  const std::vector<std::string> bad = {
      "/tiles/a/b/c.png",   "/tiles/1/2/3/4.png",  "/tiles/99999999999999999999/0/0.png",
      "/tiles/0/0/99999999999.png", "/tiles/-1/0/0.png", "/tiles/0/0/0",
      "/tiles/0/0/0.jpg",   "/tiles//0/0.png",     "/tiles/0/0/+0.png",
      "/tiles/0/0/0x1.png", "/tiles/",             "/tiles",
      "/tiles/0/0/.png",    "/tiles/0/0/0.png.png", "/tiles/0/0/0.png/",
      "/tiles/0/0//0.png"};
  for (const std::string& path : bad) {
    const Reply r = Get(port, path);
    EXPECT_EQ(r.status, 400) << path;
    EXPECT_EQ(r.header("Content-Type"), "text/plain; charset=utf-8") << path;
    EXPECT_FALSE(r.body.empty()) << path;
  }
  EXPECT_EQ(server->counters().bad_requests, bad.size());
  EXPECT_EQ(server->counters().tiles_served, 0u);
}

TEST_F(HttpServerTest, OutsideThePyramidIs404) {
  const std::vector<std::string> missing = {"/tiles/1/0/0.png", "/tiles/0/1/0.png", "/tiles/0/0/1.png",
                                            "/tiles/2147483647/0/0.png", "/nope", "/api/status/x", "/api"};
  for (const std::string& path : missing) EXPECT_EQ(Get(port, path).status, 404) << path;
  EXPECT_EQ(server->counters().not_found, missing.size());
  // Once the map grows past 256 cells, zoom 1 exists.
  source.add(300, 0, 1.0f, 10.0f);
  EXPECT_EQ(Get(port, "/tiles/1/1/0.png").status, 200);
}

TEST_F(HttpServerTest, EtagRevalidationAnswers304) {
  const Reply first = Get(port, "/tiles/0/0/0.png");
  ASSERT_EQ(first.status, 200);
  const std::string etag = first.header("ETag");
  ASSERT_GE(etag.size(), 3u);
  EXPECT_EQ(etag.front(), '"');
  EXPECT_EQ(etag.back(), '"');
  const Reply same = GetWith(port, "/tiles/0/0/0.png", "If-None-Match: " + etag + "\r\n");
  EXPECT_EQ(same.status, 304);
  EXPECT_TRUE(same.body.empty());
  EXPECT_EQ(same.header("ETag"), etag);
  EXPECT_EQ(same.header("Cache-Control"), "no-cache");
  EXPECT_EQ(GetWith(port, "/tiles/0/0/0.png", "If-None-Match: \"x\", W/" + etag + "\r\n").status, 304);
  EXPECT_EQ(GetWith(port, "/tiles/0/0/0.png", "If-None-Match: *\r\n").status, 304);
  EXPECT_EQ(GetWith(port, "/tiles/0/0/0.png", "If-None-Match: \"other\"\r\n").status, 200);
  EXPECT_EQ(GetWith(port, "/tiles/0/0/0.png", "If-None-Match: garbage\r\n").status, 200);
  EXPECT_EQ(server->counters().not_modified, 3u);
  // A change inside the tile gives it a new tag; the old one no longer matches.
  source.add(2, 3, 5.0f, 10.0f);
  const Reply changed = GetWith(port, "/tiles/0/0/0.png", "If-None-Match: " + etag + "\r\n");
  ASSERT_EQ(changed.status, 200);
  EXPECT_NE(changed.header("ETag"), etag);
  EXPECT_TRUE(IsPng(changed.body));
}

TEST_F(HttpServerTest, TileCacheServesHotTilesAndFollowsChanges) {
  ASSERT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
  const Reply hot = Get(port, "/tiles/0/0/0.png");
  ASSERT_EQ(hot.status, 200);
  TileCacheStats c = server->tileCacheStats();
  EXPECT_EQ(c.misses, 1u);
  EXPECT_EQ(c.hits, 1u);
  EXPECT_EQ(c.entries, 1u);
  // A change in the tile: the next request renders again (the cache was invalidated).
  source.add(1, 4, 2.0f, 10.0f);
  const Reply fresh = Get(port, "/tiles/0/0/0.png");
  ASSERT_EQ(fresh.status, 200);
  EXPECT_NE(fresh.header("ETag"), hot.header("ETag"));
  c = server->tileCacheStats();
  EXPECT_EQ(c.misses, 2u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").header("ETag"), fresh.header("ETag"));
  EXPECT_EQ(server->tileCacheStats().hits, 2u);
}

}  // namespace
}  // namespace tessera
