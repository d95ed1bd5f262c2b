#include "gateway/http/FoxgloveFeed.h"

#include <algorithm>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gateway/http/SenderThread.h"

#include "gateway/foxglove/OccupancyGridMessages.h"
#include "gateway/foxglove/TfMessages.h"

namespace tessera::http {

namespace fg = foxglove;
using Clock = std::chrono::steady_clock;

namespace {

uint64_t UnixNs() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
}

FoxgloveFeed::Frame Text(std::string s) { return {false, std::move(s), nullptr}; }

FoxgloveFeed::Frame Data(uint32_t subscription, uint64_t now_ns, std::shared_ptr<const std::string> payload) {
  return {true, fg::MessageDataHead(subscription, now_ns), std::move(payload)};
}

// The sensor status message: the sensors fusion reported (the source's status keys
// /api/status shows), an empty list before fusion's first status.
std::string SensorStatusJson(const nlohmann::json& status) {
  nlohmann::json j = {{"sensors", nlohmann::json::array()}};
  if (status.is_object()) {
    for (const char* key : {"sensors", "sensors_seen", "sensors_stale"}) {
      const auto it = status.find(key);
      if (it != status.end()) j[key] = *it;
    }
    if (!j["sensors"].is_array()) j["sensors"] = nlohmann::json::array();
  }
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

FoxgloveFeed::FoxgloveFeed(const HttpServerOptions& options, const MapSource& source)
    : max_clients_(options.max_foxglove_clients),
      min_interval_ms_(options.websocket_min_interval_ms),
      poll_interval_ms_(options.change_poll_interval_ms),
      max_map_cells_(options.max_export_cells),
      ping_interval_(std::max(options.request_timeout_ms, 1000)),
      write_timeout_(std::max(options.request_timeout_ms, 1000)),
      source_(source) {}

bool FoxgloveFeed::admit() {
  std::lock_guard lock(mu_);
  if (admitted_ >= max_clients_) return false;
  reserved_ = ++admitted_;
  return true;
}

void FoxgloveFeed::release() {
  std::lock_guard lock(mu_);
  if (admitted_ > 0) reserved_ = --admitted_;
}

void FoxgloveFeed::StopSender(Client& c) { StopSenderThread(c); }

uint64_t FoxgloveFeed::attach(Connection conn) {
  auto c = std::make_shared<Client>();
  c->conn = std::move(conn);
  uint64_t id = 0;
  try {
    std::lock_guard lock(mu_);
    c->sender = std::thread([this, c] { senderLoop(c.get()); });  // keeps its client alive
    id = next_id_++;
    clients_.emplace(id, c);
  } catch (...) {
    if (c->sender.joinable()) StopSender(*c);
    release();
    return 0;
  }
  return id;
}

void FoxgloveFeed::detach(uint64_t id) {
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

void FoxgloveFeed::queueReplies(Client& c, std::vector<std::string> replies) {
  {
    std::lock_guard lock(c.mu);
    // A client that sends faster than it reads loses replies, not the server memory.
    for (std::string& r : replies)
      if (c.replies.size() < kMaxQueuedReplies) c.replies.push_back(std::move(r));
  }
  c.cv.notify_all();
}

void FoxgloveFeed::onText(uint64_t id, std::string_view text) {
  std::shared_ptr<Client> c;
  {
    std::lock_guard lock(mu_);
    const auto it = clients_.find(id);
    if (it == clients_.end()) return;
    c = it->second;
  }
  fg::Subscriptions::Outcome out;
  {
    std::lock_guard lock(c->mu);
    out = c->subs.apply(text);
    for (fg::Channel ch : out.subscribed) {
      if (ch == fg::Channel::kMap) c->map_due = true;
      if (ch == fg::Channel::kMapUpdates) c->updates_due = true;
      if (ch == fg::Channel::kSensorStatus) c->status_due = true;
      if (ch == fg::Channel::kTf) c->tf_due = true;
    }
  }
  if (out.malformed || out.unsupported) ++bad_messages_;
  queueReplies(*c, std::move(out.replies));
}

void FoxgloveFeed::onBinary(uint64_t id) {
  std::shared_ptr<Client> c;
  {
    std::lock_guard lock(mu_);
    const auto it = clients_.find(id);
    if (it == clients_.end()) return;
    c = it->second;
  }
  ++bad_messages_;
  queueReplies(*c, {fg::StatusJson(fg::StatusLevel::kError,
                                   "binary client messages are not supported (no clientPublish capability); ignored")});
}

void FoxgloveFeed::closeAll() {
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard lock(mu_);
    for (auto& [id, c] : clients_) all.push_back(c);
  }
  for (auto& c : all) c->conn.close();
}

void FoxgloveFeed::stopAll() {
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

std::shared_ptr<const FoxgloveFeed::MapMessage> FoxgloveFeed::mapMessage() {
  std::lock_guard lock(map_mu_);
  if (map_ && source_.version() == map_version_) return map_;
  auto plan = fg::PlanOccupancyGrid(source_, max_map_cells_);
  if (!plan) return nullptr;
  auto cdr = fg::OccupancyGridCdr(source_, *plan, fg::Ros2TimeOfNs(UnixNs()), kMapFrame);
  if (!cdr) return nullptr;
  auto m = std::make_shared<MapMessage>();
  m->raster = *plan;
  m->cdr = std::make_shared<const std::string>(std::move(*cdr));
  map_ = m;
  map_version_ = plan->version;
  return m;
}

void FoxgloveFeed::senderLoop(Client* c) {
  const auto poll = std::chrono::milliseconds(poll_interval_ms_);
  const auto update_interval = std::chrono::milliseconds(min_interval_ms_);
  // What this client holds: the grid of the last /map sent (or, without a /map
  // subscription, the grid updates were last made against) and the versions covered.
  std::optional<MapRaster> grid;
  uint64_t map_version = 0, updates_version = 0;
  bool map_sent = false;
  Clock::time_point last_map{}, last_update{}, last_status{}, last_tf{};
  std::string last_status_msg, last_tf_poses;

  auto send = [&](const Frame& f) {
    if (!c->conn.write(f)) {
      std::lock_guard lock(c->mu);
      if (!c->closing) ++dropped_;  // failed or timed out: the session has cut the connection
      return false;
    }
    ++messages_;
    return true;
  };
  if (!send(Text(fg::ServerInfoJson("tessera gateway", {{"map_frame", kMapFrame}}))) || !send(Text(fg::AdvertiseJson())))
    return;

  std::unique_lock lock(c->mu);
  while (true) {
    c->cv.wait_for(lock, poll, [&] {
      return c->closing || !c->replies.empty() || c->map_due || c->updates_due || c->status_due || c->tf_due;
    });
    if (c->closing) return;
    std::deque<std::string> replies;
    replies.swap(c->replies);
    const std::optional<uint32_t> map_sub = c->subs.of(fg::Channel::kMap);
    const std::optional<uint32_t> updates_sub = c->subs.of(fg::Channel::kMapUpdates);
    const std::optional<uint32_t> status_sub = c->subs.of(fg::Channel::kSensorStatus);
    const std::optional<uint32_t> tf_sub = c->subs.of(fg::Channel::kTf);
    const bool map_due = std::exchange(c->map_due, false);
    const bool updates_due = std::exchange(c->updates_due, false);
    const bool status_due = std::exchange(c->status_due, false);
    const bool tf_due = std::exchange(c->tf_due, false);
    lock.unlock();

    bool ok = true;
    for (std::string& r : replies) ok = ok && send(Text(std::move(r)));
    const auto now = Clock::now();
    if (!map_sub) map_sent = false;
    // A new /map_updates subscription starts from now, or from the map it holds.
    if (ok && updates_due && !map_sent) {
      updates_version = source_.version();
      last_update = now;
    }
    const uint64_t version = source_.version();
    if (ok && map_sub && (map_due || !map_sent || (version != map_version && now - last_map >= kMapInterval))) {
      if (const auto m = mapMessage()) {
        ok = send(Data(*map_sub, UnixNs(), m->cdr));
        map_sent = true;
        grid = m->raster;
        map_version = m->raster.version;
        updates_version = m->raster.version;  // later changes go out as updates
        last_map = now;
      }
    }
    if (ok && updates_sub && version != updates_version && now - last_update >= update_interval) {
      const MapChanges ch = source_.changesSince(updates_version);
      auto plan = fg::PlanOccupancyGrid(source_, max_map_cells_);
      // With a /map subscription the updates must fit the map the client holds;
      // when the map has outgrown it, the next /map (within kMapInterval) brings it.
      if (plan.ok() && !map_sub) grid = *plan;
      const bool fits = plan.ok() && !ch.everything && grid && fg::SameGrid(*grid, *plan);
      if (fits) {
        const fg::Ros2Time stamp = fg::Ros2TimeOfNs(UnixNs());
        for (const CellBounds& r : fg::UpdateRects(*grid, ch.regions, 64)) {
          auto cdr = fg::OccupancyGridUpdateCdr(source_, *grid, r, stamp, kMapFrame);
          if (!cdr) break;
          ok = send(Data(*updates_sub, UnixNs(), std::make_shared<const std::string>(std::move(*cdr))));
          if (!ok) break;
        }
      }
      // Without a map to keep whole, what the log no longer reaches is let go.
      if (fits || !map_sub) {
        updates_version = ch.version;
        last_update = now;
      }
    }
    if (ok && status_sub && (status_due || now - last_status >= kStatusInterval)) {
      std::string msg = SensorStatusJson(source_.status());
      if (status_due || msg != last_status_msg) {
        auto body = std::make_shared<const std::string>(msg);
        ok = send(Data(*status_sub, UnixNs(), std::move(body)));
        last_status_msg = std::move(msg);
      }
      last_status = now;
    }
    if (ok && tf_sub && (tf_due || now - last_tf >= kStatusInterval)) {
      // Sent when the poses changed (or on subscribing): a client's TF buffer keeps
      // the last transform of each frame.
      const nlohmann::json status = source_.status();
      nlohmann::json poses = {{"vehicles", status.value("vehicles", nlohmann::json::array())},
                              {"sensors", nlohmann::json::array()}};
      if (status.contains("sensors") && status["sensors"].is_array())
        for (const nlohmann::json& s : status["sensors"])
          if (s.is_object())
            poses["sensors"].push_back({{"sensor_id", s.value("sensor_id", nlohmann::json())},
                                        {"vehicle_id", s.value("vehicle_id", nlohmann::json())},
                                        {"T_world_sensor", s.value("T_world_sensor", nlohmann::json())}});
      std::string key = poses.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      if (tf_due || key != last_tf_poses) {
        auto cdr = fg::TfMessageCdr(poses, fg::Ros2TimeOfNs(UnixNs()), kMapFrame);
        if (cdr) ok = send(Data(*tf_sub, UnixNs(), std::make_shared<const std::string>(std::move(*cdr))));
        last_tf_poses = std::move(key);
      }
      last_tf = now;
    }
    lock.lock();
    if (!ok) return;
  }
}

}  // namespace tessera::http
