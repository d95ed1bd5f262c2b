#include "gateway/HttpServer.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace tessera {
namespace {

class FakeSource : public MapSource {
 public:
  FakeSource() {
    grid.add(1, 2, -3.0f, 10.0f);
    grid.add(3, 4, 3.0f, 10.0f);  // one chunk: Z = 0
    extra = {{"sensors", {{"seen", 2}}}, {"map", {{"samples_fused", 5}, {"chunks", 999}}}};
  }
  void withGrid(const std::function<void(const WorldGrid&)>& f) const override {
    std::lock_guard<std::mutex> lock(mu);
    f(grid);
  }
  nlohmann::json status() const override {
    std::lock_guard<std::mutex> lock(mu);
    return extra;
  }
  void mutate(const std::function<void(WorldGrid&)>& f) {
    std::lock_guard<std::mutex> lock(mu);
    f(grid);
  }

  mutable std::mutex mu;
  WorldGrid grid{0.05};
  nlohmann::json extra;
};

struct Reply {
  int status = 0;  // 0: no parsable status line
  std::string head;
  std::string body;
  std::string header(const std::string& name) const {
    const std::string key = "\r\n" + name + ": ";
    const size_t at = head.find(key);
    if (at == std::string::npos) return "";
    const size_t from = at + key.size();
    return head.substr(from, head.find("\r\n", from) - from);
  }
};

int Connect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  timeval tv{5, 0};  // a broken server fails the test instead of hanging it
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Sends raw bytes, reads until the server closes, splits status / head / body.
Reply Exchange(int port, const std::string& request) {
  Reply r;
  const int fd = Connect(port);
  if (fd < 0) return r;
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);  // "that is all": civetweb answers a cut-short request now
  std::string all;
  char buf[8192];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) all.append(buf, static_cast<size_t>(n));
  ::close(fd);
  const size_t end = all.find("\r\n\r\n");
  r.head = all.substr(0, end);
  r.body = end == std::string::npos ? "" : all.substr(end + 4);
  if (all.rfind("HTTP/1.", 0) == 0 && all.size() >= 12) r.status = std::atoi(all.c_str() + 9);
  return r;
}

Reply Request(int port, const std::string& method, const std::string& path, const std::string& body = "") {
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!body.empty()) req += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  return Exchange(port, req + "\r\n" + body);
}

Reply Get(int port, const std::string& path) { return Request(port, "GET", path); }

std::unique_ptr<HttpServer> StartOrDie(const MapSource& source, HttpServerOptions o = {}) {
  o.port = 0;
  auto s = HttpServer::Start(o, source);
  if (!s.ok()) {
    ADD_FAILURE() << s.error().ToString();
    return nullptr;
  }
  return std::move(*s);
}

bool IsPng(const std::string& body) { return body.size() > 8 && body.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0; }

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
  source.mutate([](WorldGrid& g) { g.add(300, 0, 1.0f, 10.0f); });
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
  EXPECT_DOUBLE_EQ(py.at("origin_m")[0].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(py.at("origin_m")[1].get<double>(), 64 * 0.05);
  EXPECT_DOUBLE_EQ(py.at("size_m").get<double>(), 256 * 0.05);
  const auto& map = j.at("map");
  EXPECT_EQ(map.at("chunks"), 1);        // the server's value stands
  EXPECT_EQ(map.at("known_cells"), 2);
  EXPECT_EQ(map.at("samples_fused"), 5);  // the source's field joins
  EXPECT_EQ(map.at("bounds_m").size(), 4u);
  EXPECT_EQ(j.at("sensors").at("seen"), 2);  // the source's top-level key
}

TEST_F(HttpServerTest, ServesViewer) {
  for (const char* path : {"/", "/index.html"}) {
    const Reply r = Get(port, path);
    ASSERT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.header("Content-Type"), "text/html; charset=utf-8");
    EXPECT_NE(r.body.find("<canvas"), std::string::npos);
    EXPECT_NE(r.body.find("/api/status"), std::string::npos);
    EXPECT_EQ(r.body.find("http://"), std::string::npos) << "the viewer fetches nothing external";
    EXPECT_EQ(r.body.find("https://"), std::string::npos);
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
      source.mutate([&](WorldGrid& g) { g.add(i % 700, (i * 7) % 500, 0.5f, 10.0f); });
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

}  // namespace
}  // namespace tessera
