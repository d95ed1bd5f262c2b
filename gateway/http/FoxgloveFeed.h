#pragma once
// /foxglove, the Foxglove WebSocket protocol feed (docs/gateway.md "Foxglove"):
// serverInfo and advertise on connect (gateway/foxglove/FoxgloveProtocol.h), then
// for each subscription of a client
//   /map                    the whole map at once, then again when it changed, at
//                           most once per kMapInterval;
//   /map_updates            the changed rectangles of the map last sent (the
//                           source's change log, as /ws's tiles), at most one batch
//                           per websocket_min_interval_ms; none while the map has
//                           outgrown the grid the client holds (a new /map follows);
//   /tessera/sensor_status  the source's sensors at once, then when they changed,
//                           at most once per kStatusInterval;
//   /tf                     the vehicles' and sensors' frames (gateway/foxglove/
//                           TfMessages.h) likewise, when their poses changed.
// One sender thread per client (at most max_foxglove_clients), as /ws: a client
// that does not read blocks only itself, for at most the write timeout, then it is
// cut. It polls the source every change_poll_interval_ms (one version() call when
// nothing changed). The map message is built once per map version and shared by
// every client (one build at a time, so memory holds at most one map in the making
// beside the one shared). What clients send is parsed on the connection's strand
// and never waits on I/O; the replies it calls for (status messages) queue for the
// sender, at most kMaxQueuedReplies.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include "gateway/HttpServer.h"
#include "gateway/MapExport.h"
#include "gateway/MapSource.h"
#include "gateway/foxglove/FoxgloveProtocol.h"

namespace tessera::http {

class FoxgloveFeed {
 public:
  // `source` must outlive the feed; its clients must be stopped (stopAll) before it goes.
  FoxgloveFeed(const HttpServerOptions& options, const MapSource& source);

  // One WebSocket message: text (head only) or binary (head, then body if any).
  struct Frame {
    bool binary = false;
    std::string head;
    std::shared_ptr<const std::string> body;  // shared between the clients sent the same map
  };
  struct Connection {
    // Sends one message, blocking the sender thread until it is written (true),
    // failed, timed out or the connection ended (false).
    std::function<bool(const Frame&)> write;
    std::function<void()> close;  // close 1001; thread-safe, does not block
    std::function<void()> abort;  // a write in progress and every later one return false at once
  };

  bool admit();    // false when max_foxglove_clients are admitted (authoritative)
  void release();  // an admitted upgrade whose handshake failed
  // The handshake is done: starts the client's sender; its id (0: could not start,
  // slot released).
  uint64_t attach(Connection conn);
  void detach(uint64_t id);  // joins the sender, frees the slot
  // What the client sent, on its connection's strand.
  void onText(uint64_t id, std::string_view text);
  void onBinary(uint64_t id);
  void countRefused() { ++refused_; }  // a frame over the cap or against RFC 6455
  void closeAll();
  void stopAll();

  std::chrono::milliseconds pingInterval() const { return ping_interval_; }
  std::chrono::milliseconds writeTimeout() const { return write_timeout_; }
  // Bytes a client may send in one message: subscribe and unsubscribe need far less.
  static constexpr size_t kMaxClientMessageBytes = 16384;
  static constexpr size_t kMaxQueuedReplies = 32;
  static constexpr std::chrono::milliseconds kMapInterval{1000};
  static constexpr std::chrono::milliseconds kStatusInterval{1000};
  // frame_id of the map messages: fusion's rt/map default (--map-frame).
  static constexpr const char* kMapFrame = "map";

  int admitted() const { return reserved_.load(); }
  bool full() const { return reserved_.load() >= max_clients_; }
  uint64_t messages() const { return messages_.load(); }        // sent, serverInfo and advertise included
  uint64_t dropped() const { return dropped_.load(); }          // clients cut because a send failed
  uint64_t refused() const { return refused_.load(); }          // clients closed for what they sent
  uint64_t badMessages() const { return bad_messages_.load(); } // malformed, unsupported or binary client messages

 private:
  struct Client {
    Connection conn;
    std::mutex mu;  // guards what follows, up to the sender
    std::condition_variable cv;
    foxglove::Subscriptions subs;
    std::deque<std::string> replies;
    bool map_due = false, updates_due = false, status_due = false, tf_due = false;
    bool closing = false;
    std::thread sender;
  };
  // The map as one CDR payload, shared.
  struct MapMessage {
    MapRaster raster;
    std::shared_ptr<const std::string> cdr;
  };
  void senderLoop(Client* c);
  std::shared_ptr<const MapMessage> mapMessage();
  void queueReplies(Client& c, std::vector<std::string> replies);
  static void StopSender(Client& c);

  const int max_clients_, min_interval_ms_, poll_interval_ms_;
  const uint64_t max_map_cells_;
  const std::chrono::milliseconds ping_interval_, write_timeout_;
  const MapSource& source_;
  std::mutex mu_;  // guards clients_, admitted_, next_id_
  std::map<uint64_t, std::shared_ptr<Client>> clients_;
  int admitted_ = 0;
  std::atomic<int> reserved_{0};
  uint64_t next_id_ = 1;
  std::mutex map_mu_;  // one map build at a time; guards map_
  std::shared_ptr<const MapMessage> map_;
  uint64_t map_version_ = 0;
  std::atomic<uint64_t> messages_{0}, dropped_{0}, refused_{0}, bad_messages_{0};
};

}  // namespace tessera::http
