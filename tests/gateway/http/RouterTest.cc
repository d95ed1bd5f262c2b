// The routing table's rules before any route: HEAD, methods, odd paths
// (gateway/http/Router.h).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

TEST_F(HttpServerTest, HeadHasHeadersOnly) {
  const Reply r = Request(port, "HEAD", "/tiles/0/0/0.png");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "image/png");
  EXPECT_GT(std::stoi(r.header("Content-Length")), 8);
  EXPECT_TRUE(r.body.empty());
}

TEST_F(HttpServerTest, OtherMethodsAre405) {
  for (const char* method : {"POST", "PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const Reply r = Request(port, method, "/tiles/0/0/0.png", "payload");
    EXPECT_EQ(r.status, 405) << method;
    EXPECT_EQ(r.header("Allow"), "GET, HEAD") << method;
  }
  EXPECT_EQ(server->counters().method_not_allowed, 5u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

TEST_F(HttpServerTest, PathTraversalNeverLeavesTheRoutes) {
  const std::vector<std::string> paths = {
      "/../etc/passwd",          "/tiles/../../etc/passwd",        "/tiles/%2e%2e/%2e%2e/etc/passwd",
      "/%2e%2e/%2e%2e/etc/passwd", "/tiles/0/0%2f0.png",           "/tiles/0%2F0%2F0.png",
      "/tiles/0/0/0.png%00",     "/tiles/0/0/..%5c..%5cwin.ini",   "/api/status/../../etc/passwd",
      "/tiles/0/0/0.png/..",     "/%2fetc%2fpasswd",               "/tiles/./0/0/0.png",
      "/map.pgm/../../etc/shadow", "/api%2fstatus",                "//etc/passwd",
      "/tiles/0/0/%30.png",      "/index.html/..",                 "/ws/../etc/passwd"};
  for (const std::string& path : paths) {
    const Reply r = Get(port, path);
    EXPECT_TRUE(r.status == 400 || r.status == 404) << path << " -> " << r.status;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << path;
  }
  EXPECT_GE(server->counters().odd_paths, 14u);
  EXPECT_EQ(server->counters().tiles_served, 0u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

}  // namespace
}  // namespace tessera
