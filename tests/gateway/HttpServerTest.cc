// The HTTP server as a whole (gateway/HttpServer.h): start, stop, options, the port,
// and what the server cuts before routing (garbage, oversized heads, slow and idle clients).
// Each endpoint family has its tests in tests/gateway/http/.
#include "gateway/HttpServer.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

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
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument) << s.error().ToString();  // a host without IPv6
  }
}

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
  EXPECT_GE(server->counters().rejected_before_routing, 1u);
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
  EXPECT_GE(server->counters().rejected_before_routing, 1u) << "cuts are counted";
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

}  // namespace
}  // namespace tessera
