#include "gateway/http/WebSocketFeed.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "core/IntegerDivision.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/PyramidJson.h"
#include "gateway/http/SenderThread.h"

namespace tessera::http {

using Clock = std::chrono::steady_clock;

namespace {
// Text for a client: strings from the network (sensor and vehicle ids are bytes on the
// wire) that are not UTF-8 become U+FFFD instead of throwing in a sender's thread.
std::string ClientText(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }
}  // namespace

nlohmann::json PosesMessage(const nlohmann::json& status) {
  using nlohmann::json;
  if (!status.is_object()) return nullptr;
  const auto stamp = status.find("fusion_stamp_ns");
  if (stamp == status.end() || !stamp->is_number_integer() || stamp->get<int64_t>() == 0) return nullptr;
  json sensors = json::array();
  if (const auto list = status.find("sensors"); list != status.end() && list->is_array()) {
    for (const json& s : *list) {
      if (!s.is_object() || !s.contains("T_world_sensor") || !s["T_world_sensor"].is_object()) continue;
      sensors.push_back({{"sensor_id", s.value("sensor_id", "")},
                         {"vehicle_id", s.value("vehicle_id", json(nullptr))},
                         {"T_world_sensor", s["T_world_sensor"]},
                         {"fov", s.value("fov", json(nullptr))},
                         {"last_sample_ns", s.value("last_sample_ns", int64_t{0})}});
    }
  }
  const auto vehicles = status.find("vehicles");
  return {{"type", "poses"},
          {"stamp_ns", *stamp},
          {"vehicles", vehicles != status.end() && vehicles->is_array() ? *vehicles : json::array()},
          {"sensors", std::move(sensors)}};
}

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

void WebSocketFeed::StopSender(Client& c) { StopSenderThread(c); }

uint64_t WebSocketFeed::attach(Connection conn, MapSync& sync) {
  auto c = std::make_shared<Client>();
  c->conn = std::move(conn);
  uint64_t id = 0;
  try {
    sync.sync();
    // Registered with no sync in between: every change after hello's version reaches it.
    sync.withSynced([&](const TilePyramid& cur, uint64_t version) {
      c->hello = ClientText({{"type", "hello"}, {"version", version}, {"pyramid", PyramidJson(cur, source_.cellSize())}});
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

std::pair<int64_t, std::shared_ptr<const std::string>> WebSocketFeed::poses() {
  std::lock_guard lock(poses_mu_);
  const auto now = Clock::now();
  if (now - poses_read_ >= std::chrono::milliseconds(kPosesPollMs)) {
    poses_read_ = now;
    const nlohmann::json m = PosesMessage(source_.status());
    const int64_t stamp = m.is_null() ? 0 : m["stamp_ns"].get<int64_t>();
    if (stamp != poses_stamp_ns_) {
      poses_stamp_ns_ = stamp;
      poses_text_ = stamp == 0 ? nullptr : std::make_shared<const std::string>(ClientText(m));
    }
  }
  return {poses_stamp_ns_, poses_text_};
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
    const auto map_changed = [&] { return c->reload || !c->tiles.empty(); };
    // A map change wakes the sender at once; new poses are looked for every kPosesPollMs.
    c->cv.wait_for(lock, std::chrono::milliseconds(kPosesPollMs), [&] { return c->closing || map_changed(); });
    if (c->closing) return;
    lock.unlock();
    const auto [poses_stamp, poses_text] = poses();  // reads the source: not under the client's lock
    lock.lock();
    const bool poses_changed = poses_stamp != 0 && poses_stamp != c->poses_stamp_ns;
    if (!map_changed() && !poses_changed) continue;
    // At most one message per interval: wait out the rest of it (changes coalesce).
    if (c->cv.wait_until(lock, last + interval, [&] { return c->closing; })) return;
    // New poses first: they come once per fusion status, while a busy map changes in
    // every interval and would hold them back forever; its tiles wait one interval.
    if (poses_changed) {
      c->poses_stamp_ns = poses_stamp;
      msg = *poses_text;
      continue;
    }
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
    msg = ClientText(j);
  }
}

}  // namespace tessera::http
