#include "gateway/http/WebSocketFeed.h"

#include <CivetServer.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>

#include "core/IntegerDivision.h"
#include "gateway/http/ConnectionSocket.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/PyramidJson.h"
#include "gateway/http/WebSocketReader.h"

namespace tessera::http {

using Clock = std::chrono::steady_clock;

WebSocketFeed::WebSocketFeed(const HttpServerOptions& options, const MapSource& source)
    : max_clients_(options.max_websocket_clients),
      min_interval_ms_(options.websocket_min_interval_ms),
      max_tiles_(options.websocket_max_tiles),
      // A listening viewer answers pings by itself; one that does not is gone.
      ping_interval_(std::max(options.request_timeout_ms, 1000)),
      source_(source) {}

int WebSocketFeed::onConnect(const mg_connection* conn) {
  std::lock_guard lock(mu_);
  if (static_cast<int>(admitted_.size()) >= max_clients_) return 1;  // refused
  admitted_.insert(conn);
  reserved_ = static_cast<int>(admitted_.size());
  return 0;
}

void WebSocketFeed::onConnectionClose(const mg_connection* conn) {
  std::lock_guard lock(mu_);
  if (admitted_.erase(conn) > 0) reserved_ = static_cast<int>(admitted_.size());
}

void WebSocketFeed::StopSender(Client& c) {
  {
    std::lock_guard lock(c.mu);
    c.closing = true;
  }
  c.cv.notify_all();
  if (c.sender.joinable()) c.sender.join();
}

void WebSocketFeed::onReady(mg_connection* conn, MapSync& sync) {
  auto c = std::make_shared<Client>();
  c->conn = conn;
  try {
    sync.sync();
    // Registered with no sync in between: every change after hello's version reaches it.
    sync.withSynced([&](const TilePyramid& cur, uint64_t version) {
      c->hello = nlohmann::json{{"type", "hello"}, {"version", version}, {"pyramid", PyramidJson(cur, source_.cellSize())}}
                     .dump();
      c->sender = std::thread([this, raw = c.get()] { senderLoop(raw); });
      std::lock_guard lock(mu_);
      clients_.emplace(conn, c);
    });
  } catch (...) {
    if (c->sender.joinable()) StopSender(*c);
  }
}

void WebSocketFeed::readClient(mg_connection* conn, int server_port) {
  const mg_request_info* ri = mg_get_request_info(conn);
  const int fd = FindConnectionSocket(server_port, ri->remote_addr, ri->remote_port);
  if (fd >= 0) {
    WebSocketReader reader(fd, stopping_, ping_interval_, [conn](int opcode, const char* data, size_t length) {
      return mg_websocket_write(conn, opcode, data, length);
    });
    if (WebSocketReader::IsRefusal(reader.run())) ++refused_;
    // civetweb's reading finds the end of the stream at once; what the client
    // still sends is not read.
    ::shutdown(fd, SHUT_RD);
  } else {
    // Without the socket the client's frames cannot be bounded: close (1011).
    const char code[2] = {0x03, static_cast<char>(0xf3)};
    mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, code, sizeof code);
  }
  mg_disable_connection_keep_alive(conn);  // and civetweb closes the connection
}

void WebSocketFeed::onClose(const mg_connection* conn) {
  std::shared_ptr<Client> c;
  {
    std::lock_guard lock(mu_);
    const auto it = clients_.find(conn);
    if (it != clients_.end()) {
      c = it->second;
      clients_.erase(it);
    }
    admitted_.erase(conn);
    reserved_ = static_cast<int>(admitted_.size());
  }
  // The connection is reused once this returns: its sender must be gone.
  if (c) StopSender(*c);
}

bool WebSocketFeed::changedTiles(const TilePyramid& p, const MapChanges& ch,
                                 std::set<std::pair<int64_t, int64_t>>* tiles) const {
  const int64_t n = TilePyramid::TilesPerSide(p.maxZoom());
  const int64_t span = TilePyramid::kTilePx;
  for (const CellBounds& r : ch.regions) {
    if (r.empty()) continue;
    const int64_t x0 = std::max<int64_t>(FloorDiv(r.min_x - p.originX(), span), 0);
    const int64_t x1 = std::min<int64_t>(FloorDiv(r.max_x - 1 - p.originX(), span), n - 1);
    const int64_t y0 = std::max<int64_t>(FloorDiv(p.originTop() - r.max_y, span), 0);
    const int64_t y1 = std::min<int64_t>(FloorDiv(p.originTop() - 1 - r.min_y, span), n - 1);
    if (x1 < x0 || y1 < y0) continue;
    if (static_cast<uint64_t>(x1 - x0 + 1) * static_cast<uint64_t>(y1 - y0 + 1) > static_cast<uint64_t>(max_tiles_))
      return false;
    for (int64_t y = y0; y <= y1; ++y)
      for (int64_t x = x0; x <= x1; ++x) tiles->emplace(x, y);
    if (tiles->size() > static_cast<size_t>(max_tiles_)) return false;
  }
  return true;
}

void WebSocketFeed::notify(const TilePyramid& p, const MapChanges& ch, bool moved) {
  std::lock_guard lock(mu_);
  if (clients_.empty()) return;
  // The finest-zoom tiles the regions meet (computed once for all clients).
  std::set<std::pair<int64_t, int64_t>> tiles;
  const bool overflow = moved || !changedTiles(p, ch, &tiles);
  const nlohmann::json pj = PyramidJson(p, source_.cellSize());
  for (auto& [conn, c] : clients_) {
    {
      std::lock_guard client_lock(c->mu);
      c->version = ch.version;
      c->max_zoom = p.maxZoom();
      c->pyramid_json = pj;
      if (overflow) {
        c->reload = true;
      } else if (!c->reload) {
        c->tiles.insert(tiles.begin(), tiles.end());
        if (c->tiles.size() > static_cast<size_t>(max_tiles_)) c->reload = true;
      }
      if (c->reload) c->tiles.clear();
    }
    c->cv.notify_all();
  }
}

void WebSocketFeed::senderLoop(Client* c) {
  const auto interval = std::chrono::milliseconds(min_interval_ms_);
  std::unique_lock lock(c->mu);
  std::string msg = std::move(c->hello);
  Clock::time_point last{};
  while (true) {
    if (!msg.empty()) {
      lock.unlock();
      const int n = mg_websocket_write(c->conn, MG_WEBSOCKET_OPCODE_TEXT, msg.data(), msg.size());
      lock.lock();
      last = Clock::now();
      msg.clear();
      if (n <= 0) {
        c->dead = true;
        ++dropped_;
        return;  // the connection's worker closes it when its read fails or times out
      }
      ++messages_;
    }
    c->cv.wait(lock, [&] { return c->closing || c->reload || !c->tiles.empty(); });
    if (c->closing) return;
    // At most one message per interval: wait out the rest of it (changes coalesce).
    if (c->cv.wait_until(lock, last + interval, [&] { return c->closing; })) return;
    nlohmann::json j;
    if (c->reload) {
      j = {{"type", "pyramid"}, {"version", c->version}, {"pyramid", c->pyramid_json}};
    } else {
      nlohmann::json list = nlohmann::json::array();
      for (const auto& [x, y] : c->tiles) list.push_back({x, y});
      j = {{"type", "tiles"}, {"version", c->version}, {"max_zoom", c->max_zoom}, {"tiles", std::move(list)}};
    }
    c->reload = false;
    c->tiles.clear();
    msg = j.dump();
  }
}

}  // namespace tessera::http
