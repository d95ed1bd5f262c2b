#pragma once
// /ws, the change feed: server -> client JSON messages (docs/gateway.md). "hello"
// first (version and pyramid), then "tiles" (the finest-zoom tiles changed) or
// "pyramid" (reload everything: the pyramid moved, or too many tiles changed), and
// "poses" (where the vehicles and sensors are) whenever fusion's status brings new
// ones: each sender looks at the source's status every kPosesPollMs.
//
// One sender thread per client (at most max_websocket_clients), so a client that
// does not read blocks only itself (for at most the write timeout, request_timeout_ms,
// then it is cut); what waits to be sent is one coalesced tile set of at most
// websocket_max_tiles, beyond which it becomes a "pyramid" message; at most one
// message per websocket_min_interval_ms. Admission is counted from the upgrade to
// the connection's end. The connection itself, and what clients send, are
// gateway/http/WebSocketSession.h's.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"
#include "gateway/TilePyramid.h"

namespace tessera::http {

class MapSync;

// The "poses" message of a source status (MapSource::status(): "fusion_stamp_ns",
// "vehicles", "sensors" as gateway/MapFeed.cc writes them): the vehicles as they are,
// and of each sensor with a known pose its id, vehicle, T_world_sensor and field of
// view. Null when the status has no fusion stamp (no fusion status yet).
nlohmann::json PosesMessage(const nlohmann::json& status);

class WebSocketFeed {
 public:
  // `source` must outlive the feed; its clients must be closed (onClose) before it goes.
  WebSocketFeed(const HttpServerOptions& options, const MapSource& source);

  // What the feed needs of a connected client.
  struct Connection {
    // Sends one text message, blocking the client's sender thread until it is
    // written (true), failed, timed out or the connection ended (false).
    std::function<bool(const std::string&)> write;
    // Ends the connection (close 1001); thread-safe, does not block.
    std::function<void()> close;
    // Makes a write in progress, and every later one, return false at once; no I/O.
    std::function<void()> abort;
  };

  // The authoritative admission (the router's full() check can race): false when
  // max_websocket_clients are admitted.
  bool admit();
  // An admitted upgrade whose handshake failed: its slot is free again.
  void release();
  // The handshake is done: sends hello as of the synced version and registers the
  // client; its id for detach (0 when it could not be registered: slot released).
  uint64_t attach(Connection conn, MapSync& sync);
  // The connection ended: joins its sender (after which `write` is not called
  // again) and frees its slot.
  void detach(uint64_t id);
  // A client closed for what it sent (a frame over the cap, against RFC 6455).
  void countRefused() { ++refused_; }
  // The server is stopping: every client's close() is called (close 1001).
  void closeAll();
  // Then, before the server's threads stop: every client's writes aborted and its
  // sender joined; the clients are forgotten (a later detach finds nothing).
  void stopAll();
  // How often a silent client is pinged; one silent for two intervals is cut.
  std::chrono::milliseconds pingInterval() const { return ping_interval_; }
  // The longest a message may take to be written before its client is cut.
  std::chrono::milliseconds writeTimeout() const { return write_timeout_; }
  // Bytes a client may send in one message (what it sends is ignored).
  static constexpr size_t kMaxClientMessageBytes = 4096;
  // How often a sender looks for new poses: well within fusion's status period, so a
  // marker moves as soon as the gateway knows.
  static constexpr int kPosesPollMs = 250;

  // MapSync's report of a change (called under its lock, before the synced version
  // moves): queues the finest-zoom tiles the regions meet, or a reload.
  void notify(const TilePyramid& p, const MapChanges& ch, bool moved);

  int admitted() const { return reserved_.load(); }  // may be read without the lock
  bool full() const { return reserved_.load() >= max_clients_; }
  uint64_t messages() const { return messages_.load(); }  // sent, hello included
  uint64_t dropped() const { return dropped_.load(); }    // clients cut because a send failed
  uint64_t refused() const { return refused_.load(); }    // clients closed for what they sent

 private:
  struct Client {
    Connection conn;
    std::mutex mu;
    std::condition_variable cv;
    std::string hello;                            // sent first
    std::set<std::pair<int64_t, int64_t>> tiles;  // finest-zoom tiles changed, not yet sent
    bool reload = false;                          // send "pyramid" instead
    uint64_t version = 0;                         // newest version the pending state covers
    nlohmann::json pyramid_json;                  // for "pyramid" messages
    int max_zoom = 0;
    int64_t poses_stamp_ns = 0;                   // fusion stamp of the last "poses" sent
    bool closing = false, dead = false;
    std::thread sender;
  };
  void senderLoop(Client* c);
  // The finest-zoom tiles the regions meet; false when they are more than
  // websocket_max_tiles (the clients reload instead).
  bool changedTiles(const TilePyramid& p, const MapChanges& ch, std::set<std::pair<int64_t, int64_t>>* tiles) const;
  static void StopSender(Client& c);
  // The newest "poses" message (stamp, text), read from the source at most once per
  // kPosesPollMs for all clients; stamp 0 when there is none.
  std::pair<int64_t, std::shared_ptr<const std::string>> poses();

  const int max_clients_, min_interval_ms_, max_tiles_;
  const std::chrono::milliseconds ping_interval_, write_timeout_;
  const MapSource& source_;
  std::mutex mu_;  // guards clients_, admitted_ and next_id_
  std::map<uint64_t, std::shared_ptr<Client>> clients_;
  int admitted_ = 0;              // upgrades admitted and not yet ended
  std::atomic<int> reserved_{0};  // admitted_
  uint64_t next_id_ = 1;
  std::atomic<uint64_t> messages_{0}, dropped_{0}, refused_{0};
  std::mutex poses_mu_;  // guards the three below
  std::chrono::steady_clock::time_point poses_read_{};
  int64_t poses_stamp_ns_ = 0;
  std::shared_ptr<const std::string> poses_text_;
};

}  // namespace tessera::http
