// /ws: hello, changed tiles, coalescing, reloads, limits, tokens and a client that
// never reads (gateway/http/WebSocketFeed.h).
#include <gtest/gtest.h>

#include <CivetServer.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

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
  // Until both tiles have been pushed (at least 900 ms; up to 5 s on a loaded machine,
  // where the last coalesced message can come late), then the rate.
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
