// /foxglove: the Foxglove WebSocket protocol on the gateway's port
// (gateway/http/FoxgloveFeed.h, FoxgloveSession.h): the subprotocol, serverInfo and
// advertise, the map equal to the /map.pgm export, an update after a change, the
// sensor status, and the hardening /ws has (bad messages answered and counted,
// oversized frames refused, client limit, bearer token).
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <nlohmann/json.hpp>

#include "Ros2OccupancyGridPubSubTypes.h"
#include "gateway/MapExport.h"
#include "tests/gateway/http/HttpServerFixture.h"
#include "tests/support/WaitUntil.h"

namespace tessera {
namespace {

using namespace http_test;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using nlohmann::json;
constexpr const char* kProto = "foxglove.websocket.v1";

struct FgMessage {
  bool text = false;
  std::string data;
  uint32_t subscription() const {  // of a Message Data frame
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<uint8_t>(data[1 + i])) << (8 * i);
    return v;
  }
  std::string payload() const { return data.substr(13); }
};

// A Foxglove client (Beast, blocking, a reader thread of its own): the handshake
// offering `offer`, then every message into the inbox until the connection ends.
struct FgClient {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<FgMessage> messages;
  bool closed = false;
  bool connected = false;
  std::string error, protocol;
  boost::asio::io_context ioc;
  websocket::stream<boost::asio::ip::tcp::socket> ws{ioc};
  std::thread reader;
  int fd = -1;

  FgClient(int port, const std::string& path, const std::string& offer = kProto) {
    try {
      ws.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
      ws.set_option(websocket::stream_base::decorator([offer](websocket::request_type& req) {
        req.set(beast::http::field::sec_websocket_protocol, offer);
      }));
      websocket::response_type res;
      ws.handshake(res, "127.0.0.1", path);
      protocol = std::string(res[beast::http::field::sec_websocket_protocol]);
      fd = ws.next_layer().native_handle();
      connected = true;
    } catch (const std::exception& e) {
      error = e.what();
      return;
    }
    reader = std::thread([this] {
      beast::flat_buffer buf;
      beast::error_code ec;
      while (!ec) {
        ws.read(buf, ec);
        if (ec) break;
        std::lock_guard lock(mu);
        messages.push_back({ws.got_text(), beast::buffers_to_string(buf.data())});
        buf.consume(buf.size());
        cv.notify_all();
      }
      std::lock_guard lock(mu);
      closed = true;
      cv.notify_all();
    });
  }
  ~FgClient() {
    if (connected) ::shutdown(fd, SHUT_RDWR);
    if (reader.joinable()) reader.join();
  }
  // One masked frame written as raw bytes (the reader owns the Beast stream).
  bool sendFrame(uint8_t fin_opcode, const std::string& payload, uint64_t announced) {
    std::string f(1, static_cast<char>(fin_opcode));
    if (announced < 126) {
      f += static_cast<char>(0x80 | announced);
    } else if (announced <= 0xffff) {
      f += static_cast<char>(0x80 | 126);
      f += static_cast<char>(announced >> 8);
      f += static_cast<char>(announced & 0xff);
    } else {
      f += static_cast<char>(0x80 | 127);
      for (int i = 7; i >= 0; --i) f += static_cast<char>((announced >> (8 * i)) & 0xff);
    }
    const char mask[4] = {0x11, 0x22, 0x33, 0x44};
    f.append(mask, 4);
    for (size_t i = 0; i < payload.size(); ++i) f += static_cast<char>(payload[i] ^ mask[i % 4]);
    return ::send(fd, f.data(), f.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(f.size());
  }
  bool send(const std::string& text) { return sendFrame(0x81, text, text.size()); }
  // The first message at or after `from` that satisfies `pred`; its index, or -1.
  int waitFor(size_t from, const std::function<bool(const FgMessage&)>& pred, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mu);
    int found = -1;
    cv.wait_for(lock, timeout, [&] {
      for (size_t i = from; i < messages.size(); ++i)
        if (pred(messages[i])) {
          found = static_cast<int>(i);
          return true;
        }
      return closed;
    });
    return found;
  }
  FgMessage at(int i) {
    std::lock_guard lock(mu);
    return messages.at(static_cast<size_t>(i));
  }
  size_t size() {
    std::lock_guard lock(mu);
    return messages.size();
  }
};

std::function<bool(const FgMessage&)> Op(const std::string& op) {
  return [op](const FgMessage& m) {
    if (!m.text) return false;
    const json j = json::parse(m.data, nullptr, false);
    return j.is_object() && j.value("op", "") == op;
  };
}
std::function<bool(const FgMessage&)> Data(uint32_t sub) {
  return [sub](const FgMessage& m) { return !m.text && m.data.size() >= 13 && m.data[0] == 1 && m.subscription() == sub; };
}

template <typename PubSubType, typename Msg>
bool Decode(const std::string& cdr, Msg* out) {
  eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<uint32_t>(cdr.size()));
  std::memcpy(p.data, cdr.data(), cdr.size());
  p.length = static_cast<uint32_t>(cdr.size());
  PubSubType t;
  return t.deserialize(&p, out);
}

// The pgm's pixels in ROS's order and values: what /map must carry.
std::vector<int8_t> PgmAsOccupancy(const std::string& pgm, int64_t w, int64_t h) {
  const size_t base = pgm.size() - static_cast<size_t>(w * h);
  std::vector<int8_t> out(static_cast<size_t>(w * h));
  for (int64_t row = 0; row < h; ++row)
    for (int64_t x = 0; x < w; ++x) {
      const auto px = static_cast<uint8_t>(pgm[base + static_cast<size_t>((h - 1 - row) * w + x)]);
      out[static_cast<size_t>(row * w + x)] = px == kPgmOccupied ? 100 : px == kPgmFree ? 0 : -1;
    }
  return out;
}

const std::string kUpgrade =
    "GET /foxglove HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
    "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n";

TEST(FoxgloveFeed, ServesTheMapItsUpdatesAndTheSensors) {
  WorldGridMapSource source(0.05);
  for (int64_t x = -5; x < 20; ++x) source.add(x, 3, -3.0f, 10.0f);
  for (int64_t y = 0; y < 10; ++y) source.add(19, y, 3.0f, 10.0f);
  source.setStatus({{"sensors", {{{"sensor_id", "laser_front"}, {"alive", true}}}}, {"sensors_seen", 1}});
  HttpServerOptions o;
  o.websocket_min_interval_ms = 20;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  FgClient c(server->port(), "/foxglove");
  ASSERT_TRUE(c.connected) << c.error;
  EXPECT_EQ(c.protocol, kProto);
  ASSERT_EQ(c.waitFor(0, Op("serverInfo"), std::chrono::seconds(5)), 0);
  const int adv = c.waitFor(1, Op("advertise"), std::chrono::seconds(5));
  ASSERT_EQ(adv, 1);
  const json channels = json::parse(c.at(adv).data)["channels"];
  ASSERT_EQ(channels.size(), 4u);
  ASSERT_TRUE(c.send(R"({"op":"subscribe","subscriptions":[{"id":10,"channelId":1},{"id":11,"channelId":2},)"
                     R"({"id":12,"channelId":3}]})"));

  const int mi = c.waitFor(2, Data(10), std::chrono::seconds(5));
  ASSERT_GE(mi, 0);
  nav_msgs::msg::dds_::OccupancyGrid_ grid;
  ASSERT_TRUE((Decode<nav_msgs::msg::dds_::OccupancyGrid_PubSubType>(c.at(mi).payload(), &grid)));
  EXPECT_EQ(c.at(mi).payload().substr(0, 4), std::string("\x00\x01\x00\x00", 4));
  auto plan = PlanMapExport(source, {});
  ASSERT_TRUE(plan.ok());
  auto pgm = MapPgm(source, *plan);
  ASSERT_TRUE(pgm.ok());
  EXPECT_EQ(grid.info().width(), 25u);
  EXPECT_EQ(grid.info().height(), 10u);
  EXPECT_FLOAT_EQ(grid.info().resolution(), 0.05f);
  EXPECT_DOUBLE_EQ(grid.info().origin().position().x(), plan->origin_x_m);
  EXPECT_DOUBLE_EQ(grid.info().origin().position().y(), plan->origin_y_m);
  EXPECT_DOUBLE_EQ(grid.info().origin().orientation().w(), 1.0);
  EXPECT_EQ(grid.header().frame_id(), "map");
  EXPECT_EQ(grid.data(), PgmAsOccupancy(*pgm, plan->width, plan->height));

  const int si = c.waitFor(2, Data(12), std::chrono::seconds(5));
  ASSERT_GE(si, 0);
  const json status = json::parse(c.at(si).payload());
  EXPECT_EQ(status["sensors"][0]["sensor_id"], "laser_front");
  EXPECT_EQ(status["sensors_seen"], 1);

  // A change inside the map: one update of that cell, now occupied.
  const size_t before = c.size();
  source.add(0, 3, 6.0f, 10.0f);
  const int ui = c.waitFor(before, Data(11), std::chrono::seconds(5));
  ASSERT_GE(ui, 0);
  map_msgs::msg::dds_::OccupancyGridUpdate_ up;
  ASSERT_TRUE((Decode<map_msgs::msg::dds_::OccupancyGridUpdate_PubSubType>(c.at(ui).payload(), &up)));
  EXPECT_EQ(up.x(), 5);  // cell x 0, from the map's west edge at x -5
  EXPECT_EQ(up.y(), 3);
  EXPECT_EQ(up.width(), 1u);
  EXPECT_EQ(up.height(), 1u);
  EXPECT_EQ(up.data(), std::vector<int8_t>{100});
  // Counted once the write has returned, which may be after the client read it.
  EXPECT_TRUE(WaitUntil(5, [&] { return server->counters().foxglove_messages >= 5; }));
  EXPECT_EQ(server->counters().foxglove_clients, 1u);
}

// The map outgrows the grid the client holds: no update against the old grid, but a
// new /map of the larger grid within the map interval.
TEST(FoxgloveFeed, AMapThatGrowsIsSentAgainNotUpdated) {
  WorldGridMapSource source(0.05);
  source.add(0, 0, 3.0f, 10.0f);
  HttpServerOptions o;
  o.websocket_min_interval_ms = 20;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  FgClient c(server->port(), "/foxglove");
  ASSERT_TRUE(c.connected) << c.error;
  ASSERT_GE(c.waitFor(0, Op("advertise"), std::chrono::seconds(5)), 0);
  ASSERT_TRUE(c.send(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1},{"id":2,"channelId":2}]})"));
  ASSERT_GE(c.waitFor(2, Data(1), std::chrono::seconds(5)), 0);
  const size_t before = c.size();
  const auto t0 = std::chrono::steady_clock::now();
  source.add(9, 0, 3.0f, 10.0f);   // 1 x 1 -> 10 x 1
  source.add(0, 0, -6.0f, 10.0f);  // and a change inside the old grid: still no update against it
  const int mi = c.waitFor(before, Data(1), std::chrono::seconds(5));
  ASSERT_GE(mi, 0);
  EXPECT_LE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(2500));
  nav_msgs::msg::dds_::OccupancyGrid_ grid;
  ASSERT_TRUE((Decode<nav_msgs::msg::dds_::OccupancyGrid_PubSubType>(c.at(mi).payload(), &grid)));
  EXPECT_EQ(grid.info().width(), 10u);
  EXPECT_EQ(grid.data().back(), 100);
  for (int i = static_cast<int>(before); i < mi; ++i) EXPECT_FALSE(Data(2)(c.at(i))) << "an update before the new map";
}

TEST(FoxgloveFeed, UpgradesWithoutTheSubprotocolAre400) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  Reply r = Exchange(port, kUpgrade + "Connection: close\r\n\r\n");
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.body.find(kProto), std::string::npos) << r.body;
  r = Exchange(port, kUpgrade + "Sec-WebSocket-Protocol: foxglove.websocket.v2, chat\r\n\r\n");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(Get(port, "/foxglove").status, 400);  // no upgrade at all
  EXPECT_EQ(server->counters().bad_requests, 3u);
  FgClient wrong(port, "/foxglove", "chat");
  EXPECT_FALSE(wrong.connected);
  FgClient ok(port, "/foxglove", std::string("chat, ") + kProto);
  ASSERT_TRUE(ok.connected) << ok.error;
  EXPECT_EQ(ok.protocol, kProto);
}

TEST(FoxgloveFeed, BadClientMessagesAreAnsweredCountedAndSurvived) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  FgClient c(server->port(), "/foxglove");
  ASSERT_TRUE(c.connected) << c.error;
  ASSERT_GE(c.waitFor(0, Op("advertise"), std::chrono::seconds(5)), 0);
  ASSERT_TRUE(c.send("{not json"));
  ASSERT_TRUE(c.send(R"({"op":"advertise","channels":[]})"));  // client publishing: not offered
  ASSERT_TRUE(c.sendFrame(0x82, std::string("\x01\x00\x00\x00\x00", 5), 5));  // binary client data
  const int st = c.waitFor(2, Op("status"), std::chrono::seconds(5));
  ASSERT_GE(st, 0);
  EXPECT_EQ(json::parse(c.at(st).data)["level"], 2);
  EXPECT_TRUE(WaitUntil(5, [&] { return server->counters().foxglove_bad_messages == 3; }));
  ASSERT_TRUE(c.send(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})"));
  EXPECT_GE(c.waitFor(2, Data(1), std::chrono::seconds(5)), 0);  // still served
}

TEST(FoxgloveFeed, AMessageOverTheCapIsRefusedBeforeItIsRead) {
  FakeSource source;
  auto server = StartOrDie(source);
  ASSERT_NE(server, nullptr);
  FgClient c(server->port(), "/foxglove");
  ASSERT_TRUE(c.connected) << c.error;
  ASSERT_GE(c.waitFor(0, Op("advertise"), std::chrono::seconds(5)), 0);
  ASSERT_TRUE(c.sendFrame(0x81, "", uint64_t{1} << 30));  // announces 1 GiB, sends none of it
  EXPECT_TRUE(WaitUntil(5, [&] { return server->counters().foxglove_refused == 1; }));
  EXPECT_TRUE(WaitUntil(5, [&] { return server->counters().foxglove_clients == 0; }));
}

TEST(FoxgloveFeed, ClientLimitAndBearerToken) {
  FakeSource source;
  HttpServerOptions o;
  o.max_foxglove_clients = 1;
  o.bearer_token = kToken;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  EXPECT_EQ(Exchange(port, kUpgrade + "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n").status, 401);
  FgClient first(port, std::string("/foxglove?token=") + kToken);
  ASSERT_TRUE(first.connected) << first.error;
  ASSERT_TRUE(WaitUntil(5, [&] { return server->counters().foxglove_clients == 1; }));
  const Reply r = Exchange(port, kUpgrade + "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\nAuthorization: Bearer " +
                                     kToken + "\r\n\r\n");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(server->counters().unavailable, 1u);
  EXPECT_EQ(server->counters().unauthorized, 1u);
}

}  // namespace
}  // namespace tessera
