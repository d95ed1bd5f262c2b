// /ws: hello, changed tiles, coalescing, reloads, limits, tokens, a client that
// never reads (gateway/http/WebSocketFeed.h), and what a client may send
// (gateway/http/WebSocketSession.h).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "gateway/http/WebSocketFeed.h"
#include "tests/gateway/http/HttpServerFixture.h"
#include "tests/support/WaitUntil.h"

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

// A WebSocket client (Boost.Beast, blocking, on a thread of its own): the handshake
// to `path`, then every text message into the inbox until the connection ends.
struct WsClient {
  WsInbox inbox;
  bool connected = false;
  std::string error;
  boost::asio::io_context ioc;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws{ioc};
  std::thread reader;
  int fd = -1;  // read here once, so that no other thread touches the stream

  WsClient(int port, const std::string& path) {
    try {
      ws.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
      ws.handshake("127.0.0.1", path);
      fd = ws.next_layer().native_handle();
      connected = true;
    } catch (const std::exception& e) {
      error = e.what();
      return;
    }
    reader = std::thread([this] {
      boost::beast::flat_buffer buf;
      boost::beast::error_code ec;
      while (!ec) {
        ws.read(buf, ec);
        if (ec) break;
        if (ws.got_text()) {
          const auto j = nlohmann::json::parse(boost::beast::buffers_to_string(buf.data()), nullptr, false);
          std::lock_guard lock(inbox.mu);
          inbox.messages.push_back(j);
          inbox.cv.notify_all();
        }
        buf.consume(buf.size());
      }
      std::lock_guard lock(inbox.mu);
      inbox.closed = true;
      inbox.cv.notify_all();
    });
  }
  // One text message to the server, written as raw bytes (a masked frame) on the
  // socket: Beast's stream is read by the reader thread and may not be used from
  // two threads at once.
  bool send(const std::string& text) {
    if (text.size() > 125) return false;
    std::string frame{static_cast<char>(0x81), static_cast<char>(0x80 | text.size())};
    const char mask[4] = {0x11, 0x22, 0x33, 0x44};
    frame.append(mask, 4);
    for (size_t i = 0; i < text.size(); ++i) frame += static_cast<char>(text[i] ^ mask[i % 4]);
    return ::send(fd, frame.data(), frame.size(), MSG_NOSIGNAL) ==
           static_cast<ssize_t>(frame.size());
  }
  ~WsClient() {
    // shutdown(2) ends the reader's read without touching the stream's state from
    // this thread; the socket is closed once the reader has gone.
    if (connected) ::shutdown(fd, SHUT_RDWR);
    if (reader.joinable()) reader.join();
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
  ASSERT_TRUE(ws.connected) << ws.error;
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

// A source status as gateway/MapFeed.cc writes it: one vehicle with one posed
// sensor and one sensor never fused, at fusion stamp `stamp_ns`.
nlohmann::json FleetStatus(int64_t stamp_ns, double x_m) {
  const nlohmann::json pose = {{"x_m", x_m}, {"y_m", 2.0}, {"yaw_rad", 0.5}};
  return {{"fusion_stamp_ns", stamp_ns},
          {"vehicles", {{{"vehicle_id", "front"}, {"sensors", {"front"}}, {"T_world_vehicle", pose},
                         {"last_sample_ns", stamp_ns - 1}}}},
          {"sensors", {{{"sensor_id", "front"}, {"vehicle_id", "front"}, {"T_world_sensor", pose},
                        {"fov", {{"first_angle_rad", -1.0}, {"span_rad", 2.0}, {"max_range_m", 30.0}}},
                        {"last_sample_ns", stamp_ns - 1}, {"samples_fused", 3}},
                       {{"sensor_id", "quiet"}, {"T_world_sensor", nullptr}}}}};
}

TEST(WebSocketPoses, TheMessageHoldsTheVehiclesAndThePosedSensors) {
  EXPECT_TRUE(http::PosesMessage(nlohmann::json::object()).is_null());  // no fusion status yet
  const nlohmann::json m = http::PosesMessage(FleetStatus(1'700'000'000'000'000'000, 1.0));
  EXPECT_EQ(m.at("type"), "poses");
  EXPECT_EQ(m.at("stamp_ns"), 1'700'000'000'000'000'000);
  ASSERT_EQ(m.at("vehicles").size(), 1u);
  EXPECT_EQ(m.at("vehicles")[0].at("T_world_vehicle").at("x_m"), 1.0);
  ASSERT_EQ(m.at("sensors").size(), 1u) << m.dump();  // "quiet" has no pose
  EXPECT_EQ(m.at("sensors")[0].at("vehicle_id"), "front");
  EXPECT_EQ(m.at("sensors")[0].at("fov").at("max_range_m"), 30.0);
  EXPECT_FALSE(m.at("sensors")[0].contains("samples_fused"));  // poses only
}

TEST(HttpServer, WebSocketPushesNewPoses) {
  WorldGridMapSource source(0.1);
  source.add(0, 0, 1.0f, 10.0f);
  source.setStatus(FleetStatus(1'700'000'000'000'000'000, 1.0));
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  WsClient ws(server->port(), "/ws");
  ASSERT_TRUE(ws.connected) << ws.error;
  ASSERT_FALSE(ws.inbox.waitFor("hello", 0, std::chrono::seconds(5)).is_null());
  size_t at = 0;
  const auto first = ws.inbox.waitFor("poses", 0, std::chrono::seconds(5), &at);
  ASSERT_FALSE(first.is_null());
  EXPECT_EQ(first.at("vehicles")[0].at("T_world_vehicle").at("x_m"), 1.0);
  // Fusion's next status: the vehicle moved; one new message, not one per poll.
  source.setStatus(FleetStatus(1'700'000'001'000'000'000, 4.0));
  const auto second = ws.inbox.waitFor("poses", at + 1, std::chrono::seconds(5), &at);
  ASSERT_FALSE(second.is_null());
  EXPECT_EQ(second.at("vehicles")[0].at("T_world_vehicle").at("x_m"), 4.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * http::WebSocketFeed::kPosesPollMs));
  EXPECT_TRUE(ws.inbox.waitFor("poses", at + 1, std::chrono::milliseconds(1)).is_null());

  // A map that changes in every interval does not hold new poses back.
  std::atomic<bool> busy{true};
  std::thread writer([&] {
    for (int i = 0; busy; ++i) {
      source.add(i % 50, 3, 1.0f, 10.0f);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  ASSERT_FALSE(ws.inbox.waitFor("tiles", at + 1, std::chrono::seconds(5)).is_null());
  source.setStatus(FleetStatus(1'700'000'002'000'000'000, 7.0));
  const auto third = ws.inbox.waitFor("poses", at + 1, std::chrono::seconds(5));
  busy = false;
  writer.join();
  ASSERT_FALSE(third.is_null());
  EXPECT_EQ(third.at("vehicles")[0].at("T_world_vehicle").at("x_m"), 7.0);
}

// Sensor ids are bytes on the wire, and fusion's status carries them as they came:
// one that is not UTF-8 reaches the viewers as U+FFFD, and the gateway goes on (the
// JSON writer's strict default threw in the sender's thread and ended the process).
TEST(HttpServer, WebSocketPosesOfASensorIdThatIsNotUtf8) {
  WorldGridMapSource source(0.1);
  source.add(0, 0, 1.0f, 10.0f);
  nlohmann::json status = FleetStatus(1'700'000'000'000'000'000, 1.0);
  status["sensors"][0]["sensor_id"] = "front\xff\xfe";
  status["vehicles"][0]["vehicle_id"] = "car\xc3";
  source.setStatus(status);
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  WsClient ws(server->port(), "/ws");
  ASSERT_TRUE(ws.connected) << ws.error;
  const auto poses = ws.inbox.waitFor("poses", 0, std::chrono::seconds(5));
  ASSERT_FALSE(poses.is_null());
  EXPECT_EQ(poses.at("sensors")[0].at("sensor_id"), "front\xef\xbf\xbd\xef\xbf\xbd");
  EXPECT_EQ(poses.at("vehicles")[0].at("vehicle_id"), "car\xef\xbf\xbd");
  // The server still answers.
  WsClient again(server->port(), "/ws");
  ASSERT_TRUE(again.connected) << again.error;
  EXPECT_FALSE(again.inbox.waitFor("hello", 0, std::chrono::seconds(5)).is_null());
}

TEST(HttpServer, WebSocketLimitsAndPlainGet) {
  FakeSource source;
  HttpServerOptions o;
  o.max_websocket_clients = 1;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(Get(server->port(), "/ws").status, 400);  // no upgrade
  WsClient first(server->port(), "/ws");
  ASSERT_TRUE(first.connected) << first.error;
  ASSERT_FALSE(first.inbox.waitFor("hello", 0, std::chrono::seconds(5)).is_null());
  const Reply second = Exchange(server->port(),
                                "GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
  EXPECT_EQ(second.status, 503);
  EXPECT_EQ(server->counters().websocket_clients, 1u);
  // Client messages are ignored, the connection stays.
  EXPECT_TRUE(first.send("hello server"));
  EXPECT_EQ(Get(server->port(), "/api/status").status, 200);
}

TEST(HttpServer, WebSocketTokenInQuery) {
  FakeSource source;
  HttpServerOptions o;
  o.bearer_token = kToken;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  WsClient bad(server->port(), "/ws?token=nope");
  EXPECT_FALSE(bad.connected);
  WsClient good(server->port(), std::string("/ws?token=") + kToken);
  ASSERT_TRUE(good.connected) << good.error;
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

// ---- What a client may send -----------------------------------------------------

// A raw WebSocket client: the upgrade, then frames byte for byte as written.
struct RawWs {
  int fd = -1;
  std::string after_upgrade;  // bytes read after the 101 head (hello, a close frame)
  explicit RawWs(int port) {
    fd = Connect(port);
    if (fd < 0) return;
    const std::string upgrade =
        "GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    ::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL);
    std::string got;
    char buf[4096];
    while (got.find("\r\n\r\n") == std::string::npos) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      got.append(buf, static_cast<size_t>(n));
    }
    if (got.rfind("HTTP/1.1 101", 0) != 0) {
      ::close(fd);
      fd = -1;
      return;
    }
    after_upgrade = got.substr(got.find("\r\n\r\n") + 4);
  }
  ~RawWs() {
    if (fd >= 0) ::close(fd);
  }
  // Sends as much of `bytes` as the server takes; the count sent.
  size_t send(const std::string& bytes) const {
    size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd, bytes.data() + sent, std::min<size_t>(bytes.size() - sent, 65536), MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += static_cast<size_t>(n);
    }
    return sent;
  }
  // Reads until the server closes (true) or `wait` passes (false).
  bool closedByServer(std::chrono::milliseconds wait) {
    const auto end = std::chrono::steady_clock::now() + wait;
    char buf[65536];
    while (std::chrono::steady_clock::now() < end) {
      timeval tv{0, 100 * 1000};
      ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n > 0) {
        after_upgrade.append(buf, static_cast<size_t>(n));
      } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        return true;
      }
    }
    return false;
  }
  // Whether a close frame with this status code came from the server.
  bool gotClose(uint16_t code) const {
    const std::string want{static_cast<char>(0x88), static_cast<char>(2), static_cast<char>(code >> 8),
                           static_cast<char>(code & 0xff)};
    return after_upgrade.find(want) != std::string::npos;
  }
};

// A client frame's head: FIN + opcode byte, the length (7, 16 or 64 bits) and, when
// masked, a mask key.
std::string FrameHead(uint8_t fin_opcode, uint64_t length, bool masked) {
  std::string h(1, static_cast<char>(fin_opcode));
  const char mask_bit = masked ? static_cast<char>(0x80) : 0;
  if (length < 126) {
    h += static_cast<char>(mask_bit | static_cast<char>(length));
  } else if (length <= 0xffff) {
    h += static_cast<char>(mask_bit | 126);
    h += static_cast<char>(length >> 8);
    h += static_cast<char>(length & 0xff);
  } else {
    h += static_cast<char>(mask_bit | 127);
    for (int i = 7; i >= 0; --i) h += static_cast<char>((length >> (8 * i)) & 0xff);
  }
  if (masked) h += std::string("\x11\x22\x33\x44", 4);
  return h;
}

// This process's resident set (the server runs in it), in bytes.
uint64_t ResidentBytes() {
  std::ifstream in("/proc/self/statm");
  uint64_t size = 0, resident = 0;
  in >> size >> resident;
  return resident * static_cast<uint64_t>(::sysconf(_SC_PAGESIZE));
}

// A client frame announcing 1 GiB is refused at its head: the connection closes
// (1009) before the payload is read, and the server's memory does not grow with
// what the client goes on sending.
TEST(HttpServer, WebSocketRefusesAFrameOverTheCapBeforeReadingIt) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  RawWs ws(server->port());
  ASSERT_GE(ws.fd, 0) << "no 101";
  const uint64_t rss_before = ResidentBytes();
  const std::string chunk(1 << 20, 'x');
  size_t sent = ws.send(FrameHead(0x82, uint64_t{1} << 30, true));
  for (int i = 0; i < 64; ++i) {
    const size_t n = ws.send(chunk);
    sent += n;
    if (n < chunk.size()) break;  // the server has closed
  }
  EXPECT_TRUE(ws.closedByServer(std::chrono::seconds(5)));
  EXPECT_TRUE(ws.gotClose(1009)) << "no close frame with 1009 (message too big)";
  const uint64_t grown = ResidentBytes() - std::min(ResidentBytes(), rss_before);
  EXPECT_LT(grown, uint64_t{16} << 20) << "the server buffered what the client sent (" << sent << " bytes sent)";
  WaitUntil(2, [&] { return server->counters().websocket_refused >= 1; });
  EXPECT_EQ(server->counters().websocket_refused, 1u);
  // Its slot is free again, and others are served.
  for (int i = 0; i < 100 && server->counters().websocket_clients != 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server->counters().websocket_clients, 0u);
  EXPECT_EQ(Get(server->port(), "/tiles/0/0/0.png").status, 200);
}

// RFC 6455: a client's frames are masked, reserved bits are 0 without extensions,
// and the opcode is one of 0, 1, 2, 8, 9, 10; control frames are whole and at most
// 125 bytes. Anything else closes the connection (1002); small data frames are
// read and ignored.
TEST(HttpServer, WebSocketClosesOnProtocolViolations) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  struct Case {
    const char* what;
    std::string bytes;
  };
  const std::vector<Case> cases = {
      {"an unmasked text frame", FrameHead(0x81, 5, false) + "hello"},
      {"opcode 3 (reserved)", FrameHead(0x83, 1, true) + "x"},
      {"opcode 0xb (reserved control)", FrameHead(0x8b, 0, true)},
      {"RSV1 set", FrameHead(0xc1, 1, true) + "x"},
      {"a ping of 126 bytes", FrameHead(0x89, 126, true) + std::string(126, 'p')},
      {"a fragmented ping", FrameHead(0x09, 1, true) + "p"},
  };
  for (const Case& c : cases) {
    RawWs ws(port);
    ASSERT_GE(ws.fd, 0) << c.what << ": no 101";
    ws.send(c.bytes);
    EXPECT_TRUE(ws.closedByServer(std::chrono::seconds(5))) << c.what << ": still open";
    EXPECT_TRUE(ws.gotClose(1002)) << c.what << ": no close frame with 1002 (protocol error)";
  }
  // Counted when the server's side of the close is done, which ends when the client
  // has closed its socket too (the last one just now).
  WaitUntil(2, [&] { return server->counters().websocket_refused >= cases.size(); });
  EXPECT_EQ(server->counters().websocket_refused, cases.size());
  // Within the rules the connection stays: small data frames (one of exactly the
  // cap) are ignored, a ping is answered with a pong carrying its payload.
  RawWs ok(port);
  ASSERT_GE(ok.fd, 0);
  ok.send(FrameHead(0x81, 5, true) + "hello");
  ok.send(FrameHead(0x82, 4096, true) + std::string(4096, 'b'));
  ok.send(FrameHead(0x89, 4, true) + std::string("\x61\x4b\x5d\x23", 4));  // "ping" masked by 11 22 33 44
  EXPECT_FALSE(ok.closedByServer(std::chrono::milliseconds(800)));
  EXPECT_NE(ok.after_upgrade.find(std::string("\x8a\x04ping", 6)), std::string::npos) << "no pong";
  EXPECT_EQ(server->counters().websocket_refused, cases.size());
  // A client's close is answered with a close, and the connection ends.
  ok.send(FrameHead(0x88, 2, true) + std::string("\x12\xca", 2));  // 1000 masked by 11 22
  EXPECT_TRUE(ok.closedByServer(std::chrono::seconds(5)));
  EXPECT_EQ(server->counters().websocket_refused, cases.size());
}

// A client silent for two ping intervals (request_timeout_ms, at least 1 s), one
// that stopped mid-frame included, is cut, not waited for: it was pinged after one
// interval, and its socket is closed after the second (no close frame: a client
// that answers nothing is not expected to read one).
TEST(HttpServer, WebSocketClosesAFrameCutShort) {
  FakeSource source;
  HttpServerOptions o;
  o.request_timeout_ms = 1000;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  RawWs ws(server->port());
  ASSERT_GE(ws.fd, 0);
  const auto t0 = std::chrono::steady_clock::now();
  ws.send(FrameHead(0x81, 10, true) + "abc");  // 3 of 10 bytes
  EXPECT_TRUE(ws.closedByServer(std::chrono::seconds(5)));
  EXPECT_NE(ws.after_upgrade.find(std::string("\x89", 1)), std::string::npos) << "not pinged first";
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  EXPECT_EQ(Get(server->port(), "/api/status").status, 200);
}

}  // namespace
}  // namespace tessera
