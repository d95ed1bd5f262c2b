#pragma once
// What every connection of the gateway's HTTP server shares (gateway/HttpServer.cc
// owns it all, and it outlives every session), and the ticket that counts a
// connection as open for as long as it lives.
#include <atomic>
#include <string>
#include <utility>

#include "gateway/HttpServer.h"

namespace tessera::http {

class FoxgloveFeed;
class MapSync;
class RequestCounters;
class Router;
class WebSocketFeed;

struct SessionContext {
  const HttpServerOptions& options;
  Router& router;
  WebSocketFeed& feed;
  FoxgloveFeed& foxglove;
  MapSync& sync;
  RequestCounters& counters;
  int port = 0;  // the bound port: absolute request URIs name it
};

// One open connection, counted in `open` from the accept to the last session that
// holds it (HTTP, then WebSocket).
class ConnectionTicket {
 public:
  explicit ConnectionTicket(std::atomic<int>* open) : open_(open) { ++*open_; }
  ConnectionTicket(ConnectionTicket&& o) noexcept : open_(std::exchange(o.open_, nullptr)) {}
  ConnectionTicket& operator=(ConnectionTicket&&) = delete;
  ConnectionTicket(const ConnectionTicket&) = delete;
  ~ConnectionTicket() {
    if (open_ != nullptr) --*open_;
  }

 private:
  std::atomic<int>* open_;
};

}  // namespace tessera::http
