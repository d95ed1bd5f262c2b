#include "gateway/http/WebSocketFeed.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "core/IntegerDivision.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/PyramidJson.h"

namespace tessera::http {

using Clock = std::chrono::steady_clock;

WebSocketFeed::WebSocketFeed(const HttpServerOptions& options, const MapSource& source)
    : max_clients_(options.max_websocket_clients),
      min_interval_ms_(options.websocket_min_interval_ms),
      max_tiles_(options.websocket_max_tiles),
      // A listening viewer answers pings by itself; one that does not is gone.
      ping_interval_(std::max(options.request_timeout_ms, 1000)),
      write_timeout_(std::max(options.request_timeout_ms, 1000)),
      source_(source) {}

bool WebSocketFeed::admit() {
  std::lock_guard lock(mu_);
  if (admitted_ >= max_clients_) return false;
  reserved_ = ++admitted_;
  return true;
}

void WebSocketFeed::release() {
  std::lock_guard lock(mu_);
  if (admitted_ > 0) reserved_ = --admitted_;
}

void WebSocketFeed::StopSender(Client& c) {
  {
    std::lock_guard lock(c.mu);
    c.closing = true;
  }
  c.cv.notify_all();
  if (!c.sender.joinable()) return;
  // The sender may hold the last reference to its session, whose end detaches it.
  if (c.sender.get_id() == std::this_thread::get_id()) {
    c.sender.detach();
  } else {
    c.sender.join();
  }
}

uint64_t WebSocketFeed::attach(Connection conn, MapSync& sync) {
  auto c = std::make_shared<Client>();
  c->conn = std::move(conn);
  uint64_t id = 0;
  try {
    sync.sync();
    // Registered with no sync in between: every change after hello's version reaches it.
    sync.withSynced([&](const TilePyramid& cur, uint64_t version) {
      c->hello = nlohmann::json{{"type", "hello"}, {"version", version}, {"pyramid", PyramidJson(cur, source_.cellSize())}}
                     .dump();
      std::lock_guard lock(mu_);
      c->sender = std::thread([this, c] { senderLoop(c.get()); });  // keeps its client alive
      id = next_id_++;
      clients_.emplace(id, c);
    });
  } catch (...) {
    if (c->sender.joinable()) StopSender(*c);
    release();
    return 0;
  }
  return id;
}

void WebSocketFeed::detach(uint64_t id) {
  std::shared_ptr<Client> c;
  {
    std::lock_guard lock(mu_);
    const auto it = clients_.find(id);
    if (it == clients_.end()) return;
    c = it->second;
    clients_.erase(it);
    if (admitted_ > 0) reserved_ = --admitted_;
  }
  StopSender(*c);
}

void WebSocketFeed::closeAll() {
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard lock(mu_);
    for (auto& [id, c] : clients_) all.push_back(c);
  }
  for (auto& c : all) c->conn.close();
}

void WebSocketFeed::stopAll() {
  std::map<uint64_t, std::shared_ptr<Client>> all;
  {
    std::lock_guard lock(mu_);
    all.swap(clients_);
    admitted_ = 0;
    reserved_ = 0;
  }
  for (auto& [id, c] : all) {
    {
      std::lock_guard lock(c->mu);
      c->closing = true;
    }
    c->conn.abort();
    StopSender(*c);
  }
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
  for (auto& [id, c] : clients_) {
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
      const bool written = c->conn.write(msg);
      lock.lock();
      last = Clock::now();
      msg.clear();
      if (!written) {
        c->dead = true;
        if (!c->closing) ++dropped_;  // failed or timed out: the session has cut the connection
        return;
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
