#pragma once
// /ws, the change feed: server -> client JSON messages (docs/gateway.md). "hello"
// first (version and pyramid), then "tiles" (the finest-zoom tiles changed) or
// "pyramid" (reload everything: the pyramid moved, or too many tiles changed).
//
// One sender thread per client, so a client that does not read blocks only itself
// (for at most civetweb's write timeout, then it is cut); what waits to be sent is
// one coalesced tile set of at most websocket_max_tiles, beyond which it becomes a
// "pyramid" message; at most one message per websocket_min_interval_ms. At most
// max_websocket_clients at once: admission is counted from the upgrade to the
// connection's end. What clients send is read by gateway/http/WebSocketReader.h,
// which closes a client on a frame over its cap or against RFC 6455.
#include <atomic>
#include <chrono>
#include <condition_variable>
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

struct mg_connection;

namespace tessera::http {

class MapSync;

class WebSocketFeed {
 public:
  // `source` must outlive the feed; its clients must be closed (onClose) before it goes.
  WebSocketFeed(const HttpServerOptions& options, const MapSource& source);

  // civetweb's WebSocket handlers, in the order civetweb calls them.
  // The authoritative admission (the router's full() check can race): 0 admits, 1 refuses.
  int onConnect(const mg_connection* conn);
  // The handshake is done: sends hello as of the synced version and registers the client.
  void onReady(mg_connection* conn, MapSync& sync);
  // Then, on civetweb's worker for the WebSocket's life: reads the client's frames
  // (WebSocketReader) until the connection ends, and leaves civetweb's own
  // reading nothing to do (it would buffer a whole frame of any length).
  void readClient(mg_connection* conn, int server_port);
  // Joins the client's sender: the connection is reused once this returns.
  void onClose(const mg_connection* conn);
  // Every connection's end: releases an admission whose WebSocket never got to its
  // close handler (a failed handshake).
  void onConnectionClose(const mg_connection* conn);

  // MapSync's report of a change (called under its lock, before the synced version
  // moves): queues the finest-zoom tiles the regions meet, or a reload.
  void notify(const TilePyramid& p, const MapChanges& ch, bool moved);

  int admitted() const { return reserved_.load(); }  // may be read without the lock
  bool full() const { return reserved_.load() >= max_clients_; }
  uint64_t messages() const { return messages_.load(); }  // sent, hello included
  uint64_t dropped() const { return dropped_.load(); }    // clients cut because a send failed
  uint64_t refused() const { return refused_.load(); }    // clients closed for what they sent
  // The server is stopping: readers end (close 1001) within 100 ms.
  void stopReaders() { stopping_ = true; }

 private:
  struct Client {
    mg_connection* conn = nullptr;
    std::mutex mu;
    std::condition_variable cv;
    std::string hello;                            // sent first
    std::set<std::pair<int64_t, int64_t>> tiles;  // finest-zoom tiles changed, not yet sent
    bool reload = false;                          // send "pyramid" instead
    uint64_t version = 0;                         // newest version the pending state covers
    nlohmann::json pyramid_json;                  // for "pyramid" messages
    int max_zoom = 0;
    bool closing = false, dead = false;
    std::thread sender;
  };
  void senderLoop(Client* c);
  // The finest-zoom tiles the regions meet; false when they are more than
  // websocket_max_tiles (the clients reload instead).
  bool changedTiles(const TilePyramid& p, const MapChanges& ch, std::set<std::pair<int64_t, int64_t>>* tiles) const;
  static void StopSender(Client& c);

  const int max_clients_, min_interval_ms_, max_tiles_;
  const std::chrono::milliseconds ping_interval_;
  const MapSource& source_;
  std::mutex mu_;  // guards clients_ and admitted_
  std::map<const mg_connection*, std::shared_ptr<Client>> clients_;
  std::set<const mg_connection*> admitted_;  // upgrades admitted and not yet closed
  std::atomic<int> reserved_{0};            // admitted_.size()
  std::atomic<uint64_t> messages_{0}, dropped_{0}, refused_{0};
  std::atomic<bool> stopping_{false};
};

}  // namespace tessera::http
