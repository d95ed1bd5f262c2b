// The bearer token on every route, the WebSocket included (gateway/http/BearerAuth.h).
#include <gtest/gtest.h>

#include <string>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

TEST(HttpServer, BearerTokenGuardsEveryRoute) {
  FakeSource source;
  HttpServerOptions o;
  o.bind_address = "0.0.0.0";
  o.bearer_token = kToken;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  const std::string good = std::string("Authorization: Bearer ") + kToken + "\r\n";
  for (const char* path : {"/", "/tiles/0/0/0.png", "/api/status", "/metrics", "/map.yaml", "/map.pgm", "/nope"}) {
    const Reply none = Get(port, path);
    EXPECT_EQ(none.status, 401) << path;
    EXPECT_EQ(none.header("WWW-Authenticate"), "Bearer realm=\"tessera\"") << path;
    EXPECT_EQ(GetWith(port, path, "Authorization: Bearer wrong-token-0123456789\r\n").status, 401) << path;
    EXPECT_EQ(GetWith(port, path, std::string("Authorization: Bearer ") + kToken + "x\r\n").status, 401) << path;
    EXPECT_EQ(GetWith(port, path, std::string("Authorization: Basic ") + kToken + "\r\n").status, 401) << path;
    const int want = std::string(path) == "/nope" ? 404 : 200;
    EXPECT_EQ(GetWith(port, path, good).status, want) << path;
    EXPECT_EQ(Get(port, std::string(path) + "?token=" + kToken).status, want) << path;
    EXPECT_EQ(Get(port, std::string(path) + "?token=" + std::string(kToken).substr(1)).status, 401) << path;
  }
  EXPECT_EQ(Request(port, "POST", "/tiles/0/0/0.png", "x").status, 401);  // auth before the method
  EXPECT_EQ(server->counters().unauthorized, 7u * 5u + 1u);
  // The WebSocket too.
  const std::string upgrade =
      "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
  { const Reply dbg = Exchange(port, upgrade + "\r\n"); EXPECT_EQ(dbg.status, 401) << "[" << dbg.head << "][" << dbg.body << "]"; }
  const Reply ws = Exchange(port, upgrade + good + "\r\n");
  EXPECT_EQ(ws.status, 101) << ws.head;
}

// A token may hold '+', '/' and '=' (RFC 6750 b64token). In ?token= the value is
// percent-decoded only: a '+' is a plus, as the viewer's links write it, not a
// space (form decoding); %2B is a plus too.
TEST(HttpServer, QueryTokenKeepsPlusSlashAndEquals) {
  FakeSource source;
  HttpServerOptions o;
  o.bearer_token = "a+b/c=d+0123456789==";
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  EXPECT_EQ(Get(port, "/api/status?token=a+b/c=d+0123456789==").status, 200);
  EXPECT_EQ(Get(port, "/api/status?token=a%2Bb%2Fc%3Dd%2B0123456789%3D%3D").status, 200);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png?x=1&token=a+b/c=d+0123456789==&y=2").status, 200);
  // A space is not a plus; a wrong or cut token, or a bad escape, stays out.
  EXPECT_EQ(Get(port, "/api/status?token=a%20b/c=d+0123456789==").status, 401);
  EXPECT_EQ(Get(port, "/api/status?token=a+b/c=d+0123456789=").status, 401);
  EXPECT_EQ(Get(port, "/api/status?token=a+b/c=d+0123456789==%").status, 401);
  EXPECT_EQ(Get(port, "/api/status?token=a+b/c=d+0123456789==%zz").status, 401);
  EXPECT_EQ(Get(port, "/api/status?xtoken=a+b/c=d+0123456789==").status, 401);
  EXPECT_EQ(GetWith(port, "/api/status", "Authorization: Bearer a+b/c=d+0123456789==\r\n").status, 200);
  EXPECT_EQ(server->counters().unauthorized, 5u);
}

}  // namespace
}  // namespace tessera
