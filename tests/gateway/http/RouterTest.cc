// The routing table's rules before any route: HEAD, methods, odd paths, header
// lines beyond what the server takes (gateway/http/Router.h), and the requests
// refused before routing (gateway/http/EarlyRefusal.h).
#include <gtest/gtest.h>

#include <chrono>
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

// A request head of `lines` header lines: Host, then fillers.
std::string HeadWithLines(const std::string& request_line, int lines) {
  std::string h = request_line + "\r\nHost: x\r\n";
  for (int i = 1; i < lines; ++i) h += "X-Filler-" + std::to_string(i) + ": v\r\n";
  return h;
}

// A server that parsed only the first 64 header lines and dropped the rest unseen
// (civetweb did) let a Content-Length or Transfer-Encoding beyond them escape the
// body check, and the body was read as a second request on the same connection
// (smuggling). Such heads are refused whole.
TEST(HttpServer, MoreHeaderLinesThanParsedAre431AndClose) {
  using namespace std::chrono_literals;
  FakeSource source;
  HttpServerOptions o;
  o.keep_alive_timeout_ms = 5000;  // a close well within it is the refusal, not the idle timeout
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  const std::string smuggled = "GET /nonexistent HTTP/1.1\r\nHost: x\r\n\r\n";
  for (const std::string& framing : {"Content-Length: " + std::to_string(smuggled.size()),
                                     std::string("Transfer-Encoding: chunked")}) {
    // 64 header lines, then the framing header as the 65th, then the body.
    const Conversation c = Converse(port, HeadWithLines("GET /api/status HTTP/1.1", 64) + framing + "\r\n\r\n" + smuggled);
    EXPECT_EQ(c.status(), 431) << framing << ": " << c.bytes.substr(0, 300);
    EXPECT_EQ(c.responses(), 1) << framing << ": the body was answered as a second request:\n" << c.bytes;
    EXPECT_NE(c.bytes.find("\r\nConnection: close\r\n"), std::string::npos) << c.bytes.substr(0, 300);
    EXPECT_NE(c.bytes.find("header lines"), std::string::npos) << "no reason given";
    EXPECT_TRUE(c.closed_by_server) << framing;
    EXPECT_LT(c.took, 2500ms) << framing;
  }
  // 64 lines with nothing after them: refused all the same (the bound is on lines,
  // 64 from more).
  EXPECT_EQ(Converse(port, HeadWithLines("GET /api/status HTTP/1.1", 64) + "\r\n").status(), 431);
  EXPECT_EQ(server->counters().too_many_headers, 3u);
  EXPECT_EQ(server->counters().bad_requests, 0u);
  // 63 lines are served, and the connection is kept.
  const Conversation ok = Converse(port, HeadWithLines("GET /api/status HTTP/1.1", 63) + "\r\n", 1000ms);
  EXPECT_EQ(ok.status(), 200);
  EXPECT_FALSE(ok.closed_by_server);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

// Methods the router does not take (TRACE among them) and request targets it does not
// route (OPTIONS *, GET *, an absolute URI for another host) are answered, not cut
// without a word; the connection closes after the answer.
TEST_F(HttpServerTest, UnroutableMethodsAndTargetsAreAnswered) {
  for (const char* line : {"TRACE / HTTP/1.1", "BREW /pot HTTP/1.1", "FOO /tiles/0/0/0.png HTTP/1.1",
                           "CONNECT 127.0.0.1:80 HTTP/1.1", "OPTIONS * HTTP/1.1"}) {
    const Conversation c = Converse(port, std::string(line) + "\r\nHost: x\r\n\r\n");
    EXPECT_EQ(c.status(), 405) << line << ": " << c.bytes.substr(0, 200);
    EXPECT_NE(c.bytes.find("\r\nAllow: GET, HEAD\r\n"), std::string::npos) << line;
    EXPECT_NE(c.bytes.find("\r\nContent-Type: text/plain"), std::string::npos) << line;
    EXPECT_EQ(c.responses(), 1) << line;
    EXPECT_TRUE(c.closed_by_server) << line;
  }
  for (const char* line : {"GET * HTTP/1.1", "GET http://elsewhere.example/ HTTP/1.1"}) {
    const Conversation c = Converse(port, std::string(line) + "\r\nHost: x\r\n\r\n");
    EXPECT_EQ(c.status(), 400) << line << ": " << c.bytes.substr(0, 200);
    EXPECT_EQ(c.responses(), 1) << line;
    EXPECT_TRUE(c.closed_by_server) << line;
  }
  // An absolute URI for this server is routed: answered once, then closed.
  const Conversation mine =
      Converse(port, "GET http://127.0.0.1:" + std::to_string(port) + "/api/status HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_NE(mine.status(), 0) << mine.bytes;
  EXPECT_EQ(mine.responses(), 1) << mine.bytes;
  EXPECT_TRUE(mine.closed_by_server);
  EXPECT_GE(server->counters().rejected_before_routing, 7u) << "refusals before routing are counted";
  EXPECT_EQ(server->counters().tiles_served, 0u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

}  // namespace
}  // namespace tessera
