#include "gateway/HttpServer.h"

#include <CivetServer.h>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <chrono>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "gateway/WorldGridMapSource.h"
#include "tests/gateway/HttpTestClient.h"

namespace tessera {
namespace {

// The server's source in these tests: a WorldGrid behind the MapSource interface,
// with status fields that overlap the server's own.
class FakeSource : public WorldGridMapSource {
 public:
  FakeSource() : WorldGridMapSource(0.05) {
    add(1, 2, -3.0f, 10.0f);
    add(3, 4, 3.0f, 10.0f);  // bounds [1, 4) x [2, 5): Z = 0, origin (1, 5)
    setStatus({{"sensors", {{"seen", 2}}}, {"map", {{"samples_fused", 5}, {"version", 999}}}});
  }
};

using http_test::Connect;
using http_test::Exchange;
using http_test::Get;
using http_test::IsPng;
using http_test::Reply;
using http_test::Request;

std::unique_ptr<HttpServer> StartOrDie(const MapSource& source, HttpServerOptions o = {}) {
  o.port = 0;
  auto s = HttpServer::Start(o, source);
  if (!s.ok()) {
    ADD_FAILURE() << s.error().ToString();
    return nullptr;
  }
  return std::move(*s);
}

class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server = StartOrDie(source);
    ASSERT_NE(server, nullptr);
    port = server->port();
    ASSERT_GT(port, 0);
  }
  FakeSource source;
  std::unique_ptr<HttpServer> server;
  int port = 0;
};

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

TEST_F(HttpServerTest, HeadHasHeadersOnly) {
  const Reply r = Request(port, "HEAD", "/tiles/0/0/0.png");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "image/png");
  EXPECT_GT(std::stoi(r.header("Content-Length")), 8);
  EXPECT_TRUE(r.body.empty());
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

TEST_F(HttpServerTest, OtherMethodsAre405) {
  for (const char* method : {"POST", "PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const Reply r = Request(port, method, "/tiles/0/0/0.png", "payload");
    EXPECT_EQ(r.status, 405) << method;
    EXPECT_EQ(r.header("Allow"), "GET, HEAD") << method;
  }
  EXPECT_EQ(server->counters().method_not_allowed, 5u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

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

TEST_F(HttpServerTest, ServesViewer) {
  for (const char* path : {"/", "/index.html"}) {
    const Reply r = Get(port, path);
    ASSERT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.header("Content-Type"), "text/html; charset=utf-8");
    EXPECT_NE(r.body.find("/api/status"), std::string::npos);
    // The viewer fetches nothing external (namespace URIs inside scripts are not fetches).
    for (const char* ext : {"src=\"http", "src='http", "url(http", "<link href=\"http", "import \"http"})
      EXPECT_EQ(r.body.find(ext), std::string::npos) << ext;
  }
}

TEST_F(HttpServerTest, GarbageDoesNotCrash) {
  std::mt19937 rng(3);
  std::string noise(2000, '\0');
  for (char& c : noise) c = static_cast<char>(rng());
  const std::vector<std::string> junk = {
      noise + "\r\n\r\n",
      "\x01\x02\x03\r\n\r\n",
      "GET\r\n\r\n",
      "GET /tiles/0/0/0.png\r\n\r\n",             // no version
      "GET /tiles/0/0/0.png HTTP/9.9\r\n\r\n",
      "BREW /pot HTTP/1.1\r\nHost: x\r\n\r\n",   // unknown method
      "GET " + std::string(100000, 'a') + " HTTP/1.1\r\n\r\n",
      "GET / HTTP/1.1\r\nContent-Length: -5\r\n\r\n",
      "GET / HTTP/1.1\r\nHost: x\r\n" + std::string(20000, 'h') + "\r\n\r\n",
      "GET /tiles/0/0/0.png HTTP/1.1\r\nHo",  // cut short: the client half-closes
  };
  for (const std::string& j : junk) {
    const Reply r = Exchange(port, j);
    EXPECT_NE(r.status, 200) << j.substr(0, 40);
  }
  for (int i = 0; i < 3; ++i) {  // connect and hang up without a byte
    const int fd = Connect(port);
    ASSERT_GE(fd, 0);
    ::close(fd);
  }
  const Reply ok = Get(port, "/tiles/0/0/0.png");
  EXPECT_EQ(ok.status, 200);
  EXPECT_TRUE(IsPng(ok.body));
}

TEST_F(HttpServerTest, ConcurrentReadsWhileTheMapGrows) {
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (int i = 0; !stop; ++i) {
      source.add(i % 700, (i * 7) % 500, 0.5f, 10.0f);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  std::vector<std::thread> readers;
  std::atomic<int> failures{0};
  for (int t = 0; t < 4; ++t) {
    readers.emplace_back([&, t] {
      for (int i = 0; i < 15; ++i) {
        const Reply r = Get(port, (i + t) % 3 == 0 ? "/api/status" : "/tiles/0/0/0.png");
        if (r.status != 200) ++failures;
      }
    });
  }
  for (auto& r : readers) r.join();
  stop = true;
  writer.join();
  EXPECT_EQ(failures, 0);
}

TEST(HttpServer, StopsOnDestruction) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  EXPECT_EQ(Get(port, "/").status, 200);
  server.reset();
  EXPECT_EQ(Connect(port), -1) << "port still open after the server was destroyed";
}

TEST(HttpServer, PortInUseIsAnEnvironmentError) {
  FakeSource source;
  auto first = StartOrDie(source);
  ASSERT_NE(first, nullptr);
  HttpServerOptions o;
  o.port = first->port();
  auto second = HttpServer::Start(o, source);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error().kind, ErrorKind::kEnvironment);
  EXPECT_NE(second.error().message.find(std::to_string(o.port)), std::string::npos) << second.error().message;
}

TEST(HttpServer, InvalidOptions) {
  FakeSource source;
  const auto expect_invalid = [&](HttpServerOptions o) {
    EXPECT_FALSE(o.validate().ok());
    auto s = HttpServer::Start(o, source);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  };
  HttpServerOptions o;
  o.port = -1;
  expect_invalid(o);
  o.port = 65536;
  expect_invalid(o);
  o = {};
  o.num_threads = 0;
  expect_invalid(o);
  o = {};
  o.bind_address = "localhost";
  expect_invalid(o);
  o = {};
  o.bind_address = "127.0.0.1,0.0.0.0";
  expect_invalid(o);
  o = {};
  o.tiles.zlib_level = -1;
  expect_invalid(o);
  EXPECT_TRUE(HttpServerOptions{}.validate().ok());
}

TEST(HttpServer, Ipv6WorksOrIsRejectedUpFront) {
  FakeSource source;
  HttpServerOptions o;
  o.bind_address = "::1";
  o.port = 0;
  auto s = HttpServer::Start(o, source);
  if (s.ok()) {
    EXPECT_GT((*s)->port(), 0);
  } else {
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument) << s.error().ToString();  // civetweb without IPv6
  }
}


Reply GetWith(int port, const std::string& path, const std::string& headers) {
  return Exchange(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + headers + "\r\n");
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
  EXPECT_EQ(server->counters().exports, 5u);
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

// ---- hardening ---------------------------------------------------------------

constexpr const char* kToken = "s3cret-token-0123456789";

TEST(HttpServer, NonLoopbackNeedsAToken) {
  FakeSource source;
  HttpServerOptions o;
  o.port = 0;
  o.bind_address = "0.0.0.0";
  auto s = HttpServer::Start(o, source);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(s.error().message.find("bearer_token"), std::string::npos) << s.error().message;
  o.bearer_token = "short";
  EXPECT_EQ(HttpServer::Start(o, source).error().kind, ErrorKind::kInvalidArgument);
  o.bearer_token = "has spaces in it, 1234567";
  EXPECT_EQ(HttpServer::Start(o, source).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackAddress("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackAddress("::1"));
  EXPECT_FALSE(IsLoopbackAddress("0.0.0.0"));
  EXPECT_FALSE(IsLoopbackAddress("192.168.1.1"));
  EXPECT_FALSE(IsLoopbackAddress("localhost"));
}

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

TEST_F(HttpServerTest, OversizedHeadersAreRejected) {
  const std::string huge = "GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(100 * 1024, 'a') + "\r\n\r\n";
  const Reply r = Exchange(port, huge);
  EXPECT_NE(r.status, 200);
  EXPECT_TRUE(r.status == 0 || (r.status >= 400 && r.status < 500)) << r.status;
  // Many header lines, each small.
  std::string many = "GET / HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 2000; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  const Reply m = Exchange(port, many + "\r\n");
  EXPECT_NE(m.status, 200);
  EXPECT_EQ(server->counters().tiles_served, 0u);
  EXPECT_GE(server->counters().civetweb_errors, 1u);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

// A client that sends its request one byte per second is cut after
// request_timeout_ms, and others are served meanwhile.
TEST(HttpServer, SlowClientsAreCutAndOthersServed) {
  FakeSource source;
  HttpServerOptions o;
  o.request_timeout_ms = 1500;
  o.num_threads = 4;
  o.max_websocket_clients = 1;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  std::vector<int> slow;
  for (int i = 0; i < 3; ++i) slow.push_back(Connect(port));  // 3 of the 4 workers
  const std::string req = "GET /tiles/0/0/0.png HTTP/1.1\r\nHost: x\r\n\r\n";
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<bool> cut(slow.size(), false);
  int served = 0;
  for (size_t i = 0; i < 8 && i < req.size(); ++i) {
    for (size_t k = 0; k < slow.size(); ++k) {
      if (!cut[k] && ::send(slow[k], &req[i], 1, MSG_NOSIGNAL) != 1) cut[k] = true;
    }
    if (Get(port, "/tiles/0/0/0.png").status == 200) ++served;
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  EXPECT_EQ(served, 8) << "others must be served while slow clients trickle";
  for (size_t k = 0; k < slow.size(); ++k) {
    // Cut by the server: the socket reads as closed (or an error answer, then closed).
    char buf[512];
    ssize_t n = 0;
    std::string got;
    while ((n = ::recv(slow[k], buf, sizeof buf, 0)) > 0) got.append(buf, static_cast<size_t>(n));
    EXPECT_TRUE(n == 0 || cut[k]) << "slow client " << k << " still open";
    EXPECT_EQ(got.find("200 OK"), std::string::npos);
    ::close(slow[k]);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
  EXPECT_GE(server->counters().civetweb_errors, 1u) << "cuts are counted";
}

// More connections than workers: the extra ones wait (and idle ones are cut at
// request_timeout_ms); the server answers again afterwards and does not crash.
TEST(HttpServer, ManyIdleConnectionsDoNotStopTheServer) {
  FakeSource source;
  HttpServerOptions o;
  o.request_timeout_ms = 300;
  o.num_threads = 4;
  o.max_websocket_clients = 1;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  std::vector<int> idle;
  for (int i = 0; i < 24; ++i) {
    const int fd = Connect(server->port());
    if (fd >= 0) idle.push_back(fd);
  }
  EXPECT_GE(idle.size(), 16u);
  const Reply r = Get(server->port(), "/tiles/0/0/0.png");  // waits for the idle ones to be cut
  EXPECT_EQ(r.status, 200);
  for (int fd : idle) ::close(fd);
  EXPECT_EQ(Get(server->port(), "/api/status").status, 200);
}

// ---- WebSocket ---------------------------------------------------------------

struct WsInbox {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<nlohmann::json> messages;
  bool closed = false;

  // The first message after index `from` of the given type, or null after timeout.
  nlohmann::json waitFor(const std::string& type, size_t from, std::chrono::milliseconds timeout, size_t* at = nullptr) {
    std::unique_lock lock(mu);
    nlohmann::json found;
    cv.wait_for(lock, timeout, [&] {
      for (size_t i = from; i < messages.size(); ++i)
        if (messages[i].value("type", "") == type) {
          found = messages[i];
          if (at != nullptr) *at = i;
          return true;
        }
      return false;
    });
    return found;
  }
  size_t size() {
    std::lock_guard lock(mu);
    return messages.size();
  }
};

int OnWsClientData(mg_connection*, int bits, char* data, size_t len, void* user) {
  auto* in = static_cast<WsInbox*>(user);
  if ((bits & 0x0f) == MG_WEBSOCKET_OPCODE_TEXT) {
    const auto j = nlohmann::json::parse(std::string(data, len), nullptr, false);
    std::lock_guard lock(in->mu);
    in->messages.push_back(j);
    in->cv.notify_all();
  }
  return 1;
}

void OnWsClientClose(const mg_connection*, void* user) {
  auto* in = static_cast<WsInbox*>(user);
  std::lock_guard lock(in->mu);
  in->closed = true;
  in->cv.notify_all();
}

struct WsClient {
  WsInbox inbox;
  mg_connection* conn = nullptr;
  std::string error;
  WsClient(int port, const std::string& path) {
    char err[256] = {};
    conn = mg_connect_websocket_client("127.0.0.1", port, 0, err, sizeof err, path.c_str(), nullptr, OnWsClientData,
                                       OnWsClientClose, &inbox);
    error = err;
  }
  ~WsClient() {
    if (conn != nullptr) mg_close_connection(conn);
  }
};

TEST(HttpServer, WebSocketPushesChangedTiles) {
  WorldGridMapSource source(0.1);
  source.add(0, 0, 1.0f, 10.0f);
  source.add(600, 600, 1.0f, 10.0f);  // [0, 601)^2: Z = 2, origin (0, 604)
  HttpServerOptions o;
  o.port = 0;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  WsClient ws(server->port(), "/ws");
  ASSERT_NE(ws.conn, nullptr) << ws.error;
  const auto hello = ws.inbox.waitFor("hello", 0, std::chrono::seconds(5));
  ASSERT_FALSE(hello.is_null());
  EXPECT_EQ(hello.at("version"), 2);
  const auto& p = hello.at("pyramid");
  EXPECT_EQ(p.at("max_zoom"), 2);
  EXPECT_EQ(p.at("tile_px"), 256);
  EXPECT_DOUBLE_EQ(p.at("cell_m").get<double>(), 0.1);
  EXPECT_NEAR(p.at("origin_m")[0].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(p.at("origin_m")[1].get<double>(), 60.4, 1e-9);
  EXPECT_NEAR(p.at("size_m").get<double>(), 102.4, 1e-9);
  // /api/status names the same pyramid.
  const auto status = nlohmann::json::parse(Get(server->port(), "/api/status").body);
  EXPECT_EQ(status.at("pyramid"), p);
  EXPECT_EQ(status.at("websocket").at("clients"), 1);

  // Cell (300, 100): finest-zoom tile x = 300 / 256 = 1, y = (604 - 101) / 256 = 1.
  source.add(300, 100, 1.0f, 10.0f);
  size_t at = 0;
  auto tiles = ws.inbox.waitFor("tiles", 0, std::chrono::seconds(5), &at);
  ASSERT_FALSE(tiles.is_null());
  EXPECT_EQ(tiles.at("version"), 3);
  EXPECT_EQ(tiles.at("max_zoom"), 2);
  EXPECT_EQ(tiles.at("tiles"), nlohmann::json::parse("[[1,1]]"));

  // A burst of changes coalesces: at most one message per 250 ms.
  const size_t before = ws.inbox.size();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20; ++i) {
    source.add(10 + i, 590, 1.0f, 10.0f);  // tile (0, 0)
    source.add(590, 10 + i, 1.0f, 10.0f);  // tile (2, 2)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Until both tiles have been pushed (at least 700 ms; up to 5 s on a loaded machine,
  // where a fixed wait once ended before the last coalesced message), then the rate.
  const std::set<std::pair<int, int>> want{{0, 0}, {2, 2}};
  std::set<std::pair<int, int>> seen;
  size_t burst_messages = 0;
  for (const auto give_up = t0 + std::chrono::seconds(5);;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    seen.clear();
    burst_messages = 0;
    {
      std::lock_guard lock(ws.inbox.mu);
      for (size_t i = before; i < ws.inbox.messages.size(); ++i) {
        ++burst_messages;
        for (const auto& t : ws.inbox.messages[i].at("tiles")) seen.emplace(t[0].get<int>(), t[1].get<int>());
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if ((seen == want && now - t0 >= std::chrono::milliseconds(900)) || now >= give_up) break;
  }
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LE(burst_messages, static_cast<size_t>(elapsed_s / 0.25) + 1);
  EXPECT_EQ(seen, want);

  // The map outgrows the pyramid: a "pyramid" message with the new one.
  source.add(5000, 0, 1.0f, 10.0f);
  const auto pyr = ws.inbox.waitFor("pyramid", 0, std::chrono::seconds(5));
  ASSERT_FALSE(pyr.is_null());
  EXPECT_GT(pyr.at("pyramid").at("max_zoom").get<int>(), 2);
  EXPECT_EQ(pyr.at("version"), source.version());
  // hello, the first tiles, the burst's and the pyramid: every one counted. The server
  // counts a message once its write returns, which can be after the client read it.
  const size_t received = ws.inbox.size();
  EXPECT_GE(received, 4u);
  for (const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
       server->counters().websocket_messages < received && std::chrono::steady_clock::now() < end;)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_GE(server->counters().websocket_messages, received);
}

TEST(HttpServer, WebSocketLimitsAndPlainGet) {
  FakeSource source;
  HttpServerOptions o;
  o.max_websocket_clients = 1;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(Get(server->port(), "/ws").status, 400);  // no upgrade
  WsClient first(server->port(), "/ws");
  ASSERT_NE(first.conn, nullptr) << first.error;
  ASSERT_FALSE(first.inbox.waitFor("hello", 0, std::chrono::seconds(5)).is_null());
  const Reply second = Exchange(server->port(),
                                "GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
  EXPECT_EQ(second.status, 503);
  EXPECT_EQ(server->counters().websocket_clients, 1u);
  // Client messages are ignored, the connection stays.
  const char hi[] = "hello server";
  EXPECT_GT(mg_websocket_client_write(first.conn, MG_WEBSOCKET_OPCODE_TEXT, hi, sizeof hi - 1), 0);
  EXPECT_EQ(Get(server->port(), "/api/status").status, 200);
}

TEST(HttpServer, WebSocketTokenInQuery) {
  FakeSource source;
  HttpServerOptions o;
  o.bearer_token = kToken;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  WsClient bad(server->port(), "/ws?token=nope");
  EXPECT_EQ(bad.conn, nullptr);
  WsClient good(server->port(), std::string("/ws?token=") + kToken);
  ASSERT_NE(good.conn, nullptr) << good.error;
  EXPECT_FALSE(good.inbox.waitFor("hello", 0, std::chrono::seconds(5)).is_null());
}

// A WebSocket client that never reads: the server goes on serving everyone else,
// and once it hangs up its slot is free again.
TEST(HttpServer, WebSocketClientThatNeverReads) {
  WorldGridMapSource source(0.1);
  source.add(0, 0, 1.0f, 10.0f);
  source.add(4000, 4000, 1.0f, 10.0f);  // Z = 4: 256 finest tiles
  HttpServerOptions o;
  o.websocket_min_interval_ms = 1;  // as many messages as the changes allow
  o.change_poll_interval_ms = 1;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  const int small = 4096;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);  // fills at once
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  const std::string upgrade =
      "GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
  ASSERT_EQ(::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL), static_cast<ssize_t>(upgrade.size()));
  // Many changes, each naming many tiles, while the client reads nothing.
  int served = 0;
  for (int i = 0; i < 200; ++i) {
    source.apply({0, 0, 4096, 4096}, [&](WorldGrid& g) { g.add((i * 97) % 4000, (i * 31) % 4000, 0.1f, 10.0f); });
    if (i % 20 == 0 && Get(port, "/tiles/0/0/0.png").status == 200) ++served;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(served, 10);
  EXPECT_EQ(nlohmann::json::parse(Get(port, "/api/status").body).at("websocket").at("clients"), 1);
  ::close(fd);
  // Its worker notices the hang-up and frees the slot.
  bool freed = false;
  for (int i = 0; i < 100 && !freed; ++i) {
    freed = server->counters().websocket_clients == 0;
    if (!freed) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(freed);
  EXPECT_EQ(Get(port, "/tiles/0/0/0.png").status, 200);
}

}  // namespace
}  // namespace tessera
