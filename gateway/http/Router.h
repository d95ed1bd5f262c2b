#pragma once
// The routing table of the gateway's HTTP server (the routes are listed in
// gateway/HttpServer.h). Before any route: the request is counted, a request of
// Request::kMaxHeaderLines header lines or more is a 431 and its connection
// closed, odd paths
// (.., %, \, //) are counted and still routed (none matches a route), the bearer
// token is checked (401 on every route, before the method), only GET and HEAD pass
// (405 with "Allow: GET, HEAD"), and a GET or HEAD with a body or with two
// Content-Length headers is a 400.
#include <chrono>
#include <string_view>

#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/http/BearerAuth.h"
#include "gateway/http/ExportEndpoint.h"
#include "gateway/http/FoxgloveFeed.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/MetricsEndpoint.h"
#include "gateway/http/Request.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"
#include "gateway/http/StatusEndpoint.h"
#include "gateway/http/TileEndpoint.h"
#include "gateway/http/WebSocketFeed.h"

namespace tessera::http {

// A WebSocket upgrade the router lets through, by route.
enum class Upgrade { kNone, kChangeFeed /* /ws */, kFoxglove /* /foxglove */ };

class Router {
 public:
  // All must outlive this.
  Router(const HttpServerOptions& options, const MapSource& source, TileCache& cache, MapSync& sync,
         RequestCounters& counters, const WebSocketFeed& feed, const FoxgloveFeed& foxglove,
         std::chrono::steady_clock::time_point started);

  // The answer; *upgrade set instead for a WebSocket upgrade the router lets
  // through (the connection then becomes a WebSocketSession or FoxgloveSession if
  // that feed admits it, and the returned Response is not sent).
  Response handle(const Request& rq, Upgrade* upgrade);

 private:
  Response route(const Request& rq, Upgrade* upgrade);
  Response webSocket(const Request& rq, Upgrade* upgrade) const;
  Response foxgloveSocket(const Request& rq, Upgrade* upgrade) const;

  const HttpServerOptions& options_;
  RequestCounters& counters_;
  const WebSocketFeed& feed_;
  const FoxgloveFeed& foxglove_;
  const BearerAuth auth_;
  TileEndpoint tiles_;
  ExportEndpoint exports_;
  StatusEndpoint status_;
  MetricsEndpoint metrics_;
};

}  // namespace tessera::http
