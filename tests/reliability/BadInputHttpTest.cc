// Bad-input matrix, row "HTTP requests" (gateway/HttpServer, docs/reliability.md).
// Every request goes out byte for byte through a raw socket. Per cell: the answer is
// an error status with a text/plain reason (or, where the server refuses the bytes
// before routing, no 200 and the connection closed), the matching counter moves,
// and the map is unchanged: HTTP is read-only, so "unchanged" is the source's
// version and the served tile's bytes, and the next good request is answered.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "gateway/HttpServer.h"
#include "gateway/WorldGridMapSource.h"
#include "tests/gateway/HttpTestClient.h"

namespace tessera {
namespace {

using http_test::Conversation;
using http_test::Converse;
using http_test::Exchange;
using http_test::Get;
using http_test::IsPng;
using http_test::Reply;
using http_test::Request;

class BadInputHttp : public ::testing::Test {
 protected:
  void SetUp() override {
    source.add(1, 2, -3.0f, 10.0f);
    source.add(3, 4, 3.0f, 10.0f);  // bounds [1, 4) x [2, 5): one tile at zoom 0
    HttpServerOptions o;
    o.port = 0;
    o.max_export_cells = 1;  // every export is "too large": the oversized cell
    auto s = HttpServer::Start(o, source);
    ASSERT_TRUE(s.ok()) << s.error().ToString();
    server = std::move(*s);
    port = server->port();
    const Reply tile = Get(port, "/tiles/0/0/0.png");
    ASSERT_EQ(tile.status, 200);
    ASSERT_TRUE(IsPng(tile.body));
    tile_before = tile.body;
    version_before = source.version();
  }
  // The map is unchanged and still served: same version, same tile bytes.
  void ExpectMapUnchangedAndServed() {
    EXPECT_EQ(source.version(), version_before);
    const Reply tile = Get(port, "/tiles/0/0/0.png");
    EXPECT_EQ(tile.status, 200);
    EXPECT_EQ(tile.body, tile_before);
  }
  // An error answer from our router: the status and a short text/plain reason.
  static void ExpectErrorAnswer(const Reply& r, int status, const std::string& what) {
    EXPECT_EQ(r.status, status) << what << ": " << r.head;
    EXPECT_EQ(r.header("Content-Type"), "text/plain; charset=utf-8") << what;
    EXPECT_FALSE(r.body.empty()) << what << ": no reason given";
  }
  // Refused before routing: never a 200, at most a 4xx, counted.
  void ExpectRefusedBeforeRouting(const std::string& request, const std::string& what) {
    const uint64_t before = server->counters().rejected_before_routing;
    const Reply r = Exchange(port, request);
    EXPECT_TRUE(r.status == 0 || (r.status >= 400 && r.status < 500)) << what << " -> " << r.status;
    EXPECT_GT(server->counters().rejected_before_routing, before) << what << ": not counted";
  }
  WorldGridMapSource source{0.05};
  std::unique_ptr<HttpServer> server;
  int port = 0;
  std::string tile_before;
  uint64_t version_before = 0;
};

TEST_F(BadInputHttp, Http_Truncated) {
  // A request head cut short (the client half-closes mid-header, or before the blank
  // line): never routed.
  ExpectRefusedBeforeRouting("GET /tiles/0/0/0.png HTTP/1.1\r\nHo", "head cut mid-header");
  ExpectRefusedBeforeRouting("GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\n", "no blank line");
  ExpectRefusedBeforeRouting("GET /tiles/0/0/0.p", "request line cut");
  // A path cut short is a malformed tile path.
  ExpectErrorAnswer(Get(port, "/tiles/0/0/0."), 400, "/tiles/0/0/0.");
  ExpectErrorAnswer(Get(port, "/tiles/0/0"), 400, "/tiles/0/0");
  EXPECT_EQ(server->counters().bad_requests, 2u);
  EXPECT_EQ(server->counters().tiles_served, 1u);  // SetUp's only
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_Oversized) {
  ExpectRefusedBeforeRouting(
      "GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(100 * 1024, 'a') + "\r\n\r\n",
      "a 100 KB header (max_request_bytes 16 KB)");
  ExpectRefusedBeforeRouting("GET /" + std::string(100 * 1024, 'a') + " HTTP/1.1\r\n\r\n", "a 100 KB path");
  // Numbers beyond int in a tile path; an export above max_export_cells.
  ExpectErrorAnswer(Get(port, "/tiles/99999999999999999999/0/0.png"), 400, "zoom beyond int");
  ExpectErrorAnswer(Get(port, "/tiles/0/0/99999999999.png"), 400, "y beyond int");
  ExpectErrorAnswer(Get(port, "/map.pgm"), 413, "export above the cell limit");
  ExpectErrorAnswer(Get(port, "/map.png?level=41"), 400, "level beyond 40");
  // More header lines than the server takes (64), a framing header among them: the
  // request is refused whole, and its body is not read as a request.
  std::string many = "GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\n";
  for (int i = 1; i < 64; ++i) many += "X-Filler-" + std::to_string(i) + ": v\r\n";
  const Reply lines = Exchange(port, many + "Content-Length: 5\r\n\r\nGET /");
  ExpectErrorAnswer(lines, 431, "65 header lines");
  EXPECT_EQ(lines.header("Connection"), "close");
  EXPECT_EQ(server->counters().too_many_headers, 1u);
  EXPECT_EQ(server->counters().bad_requests, 3u);
  EXPECT_EQ(server->counters().too_large, 1u);
  EXPECT_EQ(server->counters().exports, 0u);
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_NaN) {
  // Paths and parameters are decimal integers: "nan", "inf" and floats are malformed.
  for (const std::string& path : {"/tiles/nan/0/0.png", "/tiles/0/inf/0.png", "/tiles/0/0/NaN.png",
                                  "/tiles/0/0/0.5.png", "/tiles/0/1e1/0.png"})
    ExpectErrorAnswer(Get(port, path), 400, path);
  for (const std::string& level : {"nan", "inf", "-inf", "1e3", "0.5"})
    ExpectErrorAnswer(Get(port, "/map.png?level=" + level), 400, "?level=" + level);
  EXPECT_EQ(server->counters().bad_requests, 10u);
  EXPECT_EQ(server->counters().exports, 0u);
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_Negative) {
  for (const std::string& path : {"/tiles/-1/0/0.png", "/tiles/0/-1/0.png", "/tiles/0/0/-1.png", "/tiles/0/-0/0.png"})
    ExpectErrorAnswer(Get(port, path), 400, path);
  ExpectErrorAnswer(Get(port, "/map.yaml?level=-1"), 400, "?level=-1");
  EXPECT_EQ(server->counters().bad_requests, 5u);
  ExpectRefusedBeforeRouting("GET / HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n", "Content-Length -5");
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_InconsistentSizes) {
  // Well-formed tile coordinates that do not fit the pyramid's size at that zoom.
  for (const std::string& path : {"/tiles/0/1/0.png", "/tiles/0/0/1.png", "/tiles/3/8/0.png", "/tiles/40/0/0.png"})
    ExpectErrorAnswer(Get(port, path), 404, path);
  EXPECT_EQ(server->counters().not_found, 4u);

  // A GET whose body is shorter than it says, lengths that disagree (the
  // request-smuggling pair), a length beside Transfer-Encoding: 400, never a tile,
  // never a second request read out of the first one's body. The first is the
  // router's (a GET takes no body); the framing conflicts are the parser's, refused
  // before routing.
  const std::string get = "GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\n";
  const uint64_t rejected_before = server->counters().rejected_before_routing;
  ExpectErrorAnswer(Exchange(port, get + "Content-Length: 100\r\n\r\nabc"), 400, "short body");
  const Reply two = Exchange(port, get + "Content-Length: 5\r\nContent-Length: 40\r\n\r\n" + get + "\r\n");
  ExpectErrorAnswer(two, 400, "two Content-Length");
  EXPECT_EQ(two.body.find("200 OK"), std::string::npos) << "a smuggled request was answered";
  ExpectErrorAnswer(Exchange(port, get + "Content-Length: 3\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n"), 400,
                    "Content-Length and Transfer-Encoding");
  EXPECT_EQ(server->counters().bad_requests, 1u);
  EXPECT_EQ(server->counters().rejected_before_routing, rejected_before + 2);
  // A body that is a whole request, on a connection the client keeps open: one
  // answer, and the connection closes (the body is never read as a request).
  const std::string inner = get + "\r\n";
  const Conversation c = Converse(port, get + "Content-Length: " + std::to_string(inner.size()) + "\r\n\r\n" + inner);
  EXPECT_EQ(c.status(), 400) << c.bytes.substr(0, 200);
  EXPECT_EQ(c.responses(), 1) << "the body was answered as a request:\n" << c.bytes;
  EXPECT_TRUE(c.closed_by_server);
  EXPECT_EQ(server->counters().bad_requests, 2u);
  EXPECT_EQ(server->counters().rejected_before_routing, rejected_before + 2);
  EXPECT_EQ(server->counters().tiles_served, 1u);  // SetUp's only
  // An empty body declared as such is fine.
  EXPECT_EQ(Exchange(port, get + "Content-Length: 0\r\nConnection: close\r\n\r\n").status, 200);
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_UnknownEnum) {
  // Methods other than GET and HEAD: 405 with Allow, whatever their body.
  for (const char* method : {"POST", "PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const Reply r = Request(port, method, "/tiles/0/0/0.png", "payload");
    ExpectErrorAnswer(r, 405, method);
    EXPECT_EQ(r.header("Allow"), "GET, HEAD") << method;
  }
  EXPECT_EQ(server->counters().method_not_allowed, 5u);
  // Unknown routes and file types: 404 and 400.
  ExpectErrorAnswer(Get(port, "/tiles/0/0/0.jpg"), 400, ".jpg");
  ExpectErrorAnswer(Get(port, "/nope"), 404, "/nope");
  EXPECT_EQ(server->counters().not_found, 1u);
  // TRACE, methods HTTP does not define, and OPTIONS *, which is not a path: 405 too,
  // answered before routing (counted there), then the connection closes.
  for (const char* line : {"TRACE /tiles/0/0/0.png HTTP/1.1", "BREW /pot HTTP/1.1", "OPTIONS * HTTP/1.1"}) {
    const uint64_t before = server->counters().rejected_before_routing;
    const Reply r = Exchange(port, std::string(line) + "\r\nHost: x\r\n\r\n");
    ExpectErrorAnswer(r, 405, line);
    EXPECT_EQ(r.header("Allow"), "GET, HEAD") << line;
    EXPECT_EQ(r.header("Connection"), "close") << line;
    EXPECT_EQ(server->counters().rejected_before_routing, before + 1) << line;
  }
  // A protocol version the server does not speak: 505 (as HTTP/1.1), counted.
  const uint64_t before = server->counters().rejected_before_routing;
  const Reply v = Exchange(port, "GET /tiles/0/0/0.png HTTP/9.9\r\nHost: x\r\n\r\n");
  EXPECT_EQ(v.head.rfind("HTTP/1.1 505 ", 0), 0u) << v.head;
  EXPECT_EQ(server->counters().rejected_before_routing, before + 1);
  EXPECT_EQ(server->counters().method_not_allowed, 5u);  // routed ones only
  ExpectMapUnchangedAndServed();
}

TEST_F(BadInputHttp, Http_DuplicateOrOutOfOrder) {
  // HTTP carries no sequence numbers; what a client can send out of order is a
  // validator: an ETag of an older tile after the map moved on must get the new tile
  // (200), never a 304 that would keep the old one on its screen.
  const Reply first = Get(port, "/tiles/0/0/0.png");
  const std::string old_etag = first.header("ETag");
  ASSERT_FALSE(old_etag.empty());
  source.add(2, 3, 5.0f, 10.0f);  // the map changes inside the same tile
  const Reply stale = Request(port, "GET", "/tiles/0/0/0.png", "", "If-None-Match: " + old_etag + "\r\n");
  EXPECT_EQ(stale.status, 200);
  EXPECT_NE(stale.header("ETag"), old_etag);
  EXPECT_NE(stale.body, tile_before);
  // The same current ETag twice (a duplicate revalidation) is a 304 both times.
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(Request(port, "GET", "/tiles/0/0/0.png", "", "If-None-Match: " + stale.header("ETag") + "\r\n").status,
              304);
  EXPECT_EQ(server->counters().not_modified, 2u);
}

TEST_F(BadInputHttp, Http_FarTimestamps) {
  // Freshness is by ETag only: a client clock far in the future or the past in
  // If-Modified-Since can neither make the server answer 304 nor fail the request.
  for (const char* date : {"Fri, 31 Dec 9999 23:59:59 GMT", "Thu, 01 Jan 1970 00:00:00 GMT", "not a date"}) {
    const Reply r = Request(port, "GET", "/tiles/0/0/0.png", "", std::string("If-Modified-Since: ") + date + "\r\n");
    EXPECT_EQ(r.status, 200) << date;
    EXPECT_EQ(r.body, tile_before) << date;
  }
  EXPECT_EQ(server->counters().not_modified, 0u);
  ExpectMapUnchangedAndServed();
}

}  // namespace
}  // namespace tessera
