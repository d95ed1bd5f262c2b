#pragma once
// The gateway's HTTP server (adapter over Boost.Beast on Asio: event-driven, so an
// idle or slow connection costs a socket and a timer, never a thread): XYZ PNG
// tiles, map exports, a
// WebSocket change feed, JSON status, Prometheus metrics and the embedded viewer,
// all read through a MapSource. docs/gateway.md is the user's guide to all of it.
// The routing table and one file per endpoint family are in gateway/http/
// (Router.h, BearerAuth.h, TileEndpoint.h, ExportEndpoint.h, WebSocketFeed.h,
// FoxgloveFeed.h, StatusEndpoint.h, MetricsEndpoint.h, ViewerEndpoint.h); the
// connections are Listener.h, HttpSession.h, WebSocketSession.h and
// FoxgloveSession.h. The Foxglove protocol's messages are gateway/foxglove/.
//
// Routes (GET and HEAD only; any other method -> 405 with "Allow: GET, HEAD", and
// TRACE, CONNECT and methods HTTP does not define also close the connection; a
// query string is ignored except for the parameters named here):
//   /tiles/{z}/{x}/{y}.png  200 image/png. The pyramid is
//                           TilePyramid::FitAligned(source.bounds()), so a tile is
//                           one readLevel call (docs/tiles.md). Strong ETag (a hash
//                           of the PNG) and If-None-Match -> 304 without a body.
//                           Malformed path (non-decimal, signs, extra or empty
//                           segments, numbers beyond int, any '%') -> 400;
//                           well-formed but outside the pyramid -> 404.
//   /map.yaml, /map.pgm     the ROS map_server pair (gateway/MapExport.h); /map.png
//   /map.png                the same raster in the tile palette. ?level=K (decimal,
//                           0..40) exports a coarser level; more than
//                           max_export_cells cells -> 413. One export runs at a
//                           time (memory stays bounded); X-Map-Version names the
//                           map version each was read at.
//   /ws                     WebSocket, server -> client JSON (docs/gateway.md):
//                           hello, then "tiles" (finest-zoom tiles changed) or
//                           "pyramid" (reload all). At most max_websocket_clients
//                           at once (503 beyond); a plain GET without the upgrade
//                           -> 400. Client messages over 4 KiB, unmasked frames
//                           or anything against RFC 6455 -> closed (1009, 1002),
//                           before the payload is read (http::WebSocketSession).
//   /foxglove               WebSocket, the Foxglove protocol (foxglove.websocket.v1;
//                           gateway/http/FoxgloveFeed.h, docs/gateway.md
//                           "Foxglove"): /map, /map_updates, /tessera/sensor_status.
//                           An upgrade that does not offer the subprotocol -> 400; at
//                           most max_foxglove_clients at once (503 beyond); client
//                           messages over 16 KiB or against RFC 6455 -> closed.
//   /api/status             200 application/json: "gateway" (counters, uptime_s),
//                           "pyramid" (max_zoom, tile_px, cell_m, origin_m = the
//                           top-left corner [x, y] in metres, size_m = the square's
//                           side), "map" (version, bounds_m = observed bounds
//                           [min_x, min_y, max_x, max_y] in metres or null),
//                           "tile_cache", "websocket", plus the MapSource's keys.
//                           Where the source names one of ours, the server's fields
//                           stand and the source's other fields join that object.
//   /metrics                200 Prometheus text format 0.0.4.
//   /, /index.html          200 text/html: the viewer (gateway/web/index.html).
//   anything else           404.
//
// Hardening. Binds 127.0.0.1 by default; a non-loopback bind_address needs a
// bearer_token, and with a token every route answers 401 (WWW-Authenticate:
// Bearer) unless the request carries "Authorization: Bearer <token>" or a
// "?token=<token>" query (browsers cannot set headers on <img> and WebSocket
// requests; percent-decoded only, so '+' is a plus); the comparison takes the same
// time wherever the strings differ.
// Paths are not URL-decoded: the router sees the path as sent, so %2e%2e or %2f
// never become a traversal or a valid tile. Request heads above max_request_bytes
// (431), heads that do not parse or are cut short (400), versions other than
// HTTP/1.0 and 1.1 (505), TRACE, CONNECT and unknown methods (405), targets that are
// not a path on this server (400 or 405), and clients slower than
// request_timeout_ms are answered where the client can still read, and cut
// (http::EarlyRefusal, http::HttpSession; counted in rejected_before_routing). A
// GET or HEAD with a body (Content-Length other than 0, or Transfer-Encoding), or
// with two Content-Length headers, is a 400; a head of 64 or more header lines is a
// 431, and the connection is closed. At most max_connections are open at once; more
// are closed at accept (connections_refused). Errors carry a short text/plain body.
#include <cstdint>
#include <memory>
#include <string>

#include "core/Expected.h"
#include "gateway/MapSource.h"
#include "gateway/TileCache.h"
#include "gateway/TileRenderer.h"

namespace tessera {

struct HttpServerOptions {
  std::string bind_address = "127.0.0.1";  // numeric IPv4 or IPv6 ("0.0.0.0", "::": all)
  int port = 8080;                         // 0: the system picks a free port (see port())
  // Threads running the connections' handlers: how many requests are answered at
  // once (a tile render or an export runs on one), not how many connections are
  // open (max_connections).
  int num_threads = 4;
  // Connections open at once, HTTP and WebSocket; more are closed at accept. Start
  // raises the process's soft file descriptor limit to fit them where the hard
  // limit allows, and caps this to what fits beside the rest of the process.
  int max_connections = 4096;
  int request_timeout_ms = 10000;   // a client that has not sent its whole request by then is cut
  int keep_alive_timeout_ms = 500;  // an idle kept-alive connection frees its worker after this
  int max_request_bytes = 16384;    // request line + headers; larger -> 431
  // Required when bind_address is not loopback; 16..256 characters of
  // [A-Za-z0-9-._~+/=] (RFC 6750 b64token).
  std::string bearer_token;
  int max_websocket_clients = 4;         // each has a sender thread of its own
  int max_foxglove_clients = 4;          // /foxglove; each has a sender thread of its own
  // At most one /ws message, and one batch of /foxglove map updates, per client per interval.
  int websocket_min_interval_ms = 250;
  int websocket_max_tiles = 4096;        // more changed tiles -> one "pyramid" message
  int change_poll_interval_ms = 50;      // how often the background thread (and each /foxglove sender) polls
  // /map.* larger than this -> 413; /foxglove sends its map at the finest level within it.
  uint64_t max_export_cells = uint64_t{64} << 20;
  TileCacheOptions tile_cache;
  TileRenderOptions tiles;
  Status validate() const;
};

struct HttpCounters {
  uint64_t requests = 0;  // every request routed by the server (all outcomes)
  uint64_t tiles_served = 0;      // 200 tiles (cache hits included)
  uint64_t not_modified = 0;      // 304
  uint64_t bad_requests = 0;      // 400
  uint64_t unauthorized = 0;      // 401
  uint64_t not_found = 0;         // 404
  uint64_t method_not_allowed = 0;  // 405
  uint64_t too_large = 0;         // 413 (exports above the limit)
  uint64_t too_many_headers = 0;  // 431 (64 or more header lines)
  uint64_t unavailable = 0;       // 503 (WebSocket clients at the limit)
  uint64_t internal_errors = 0;   // 500 (a tile that failed to encode, ...)
  uint64_t odd_paths = 0;         // paths with "..", '%', '\' or "//" (all rejected)
  uint64_t rejected_before_routing = 0;  // heads malformed, oversized, cut short or timed out; unrouted methods and targets
  uint64_t connections_open = 0;         // HTTP and WebSocket, now
  uint64_t connections_refused = 0;      // closed at accept: max_connections were open
  uint64_t exports = 0;           // /map.* answered 200
  uint64_t websocket_clients = 0;  // connected now
  uint64_t websocket_messages = 0;  // sent, hello included
  uint64_t websocket_dropped = 0;   // clients cut because a send failed or timed out
  uint64_t websocket_refused = 0;   // clients closed for a frame over the cap or against RFC 6455
  uint64_t foxglove_clients = 0;    // /foxglove clients connected now
  uint64_t foxglove_messages = 0;   // sent, serverInfo and advertise included
  uint64_t foxglove_dropped = 0;    // clients cut because a send failed or timed out
  uint64_t foxglove_refused = 0;    // clients closed for a frame over the cap or against RFC 6455
  uint64_t foxglove_bad_messages = 0;  // client messages malformed, of an unsupported op, or binary
};

class HttpServer {
 public:
  // Binds and starts the workers and the change poller. kInvalidArgument for bad
  // options (a non-loopback address without a bearer_token among them),
  // kEnvironment (with the address and port) when the port cannot be bound.
  // `source` must outlive the server.
  static Expected<std::unique_ptr<HttpServer>> Start(HttpServerOptions options, const MapSource& source);
  ~HttpServer();  // closes the port and every connection (WebSockets with 1001), joins the threads
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const;  // the bound port (the chosen one when options.port was 0)
  HttpCounters counters() const;
  TileCacheStats tileCacheStats() const;

 private:
  struct Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Whether a numeric address is loopback (127.0.0.0/8, ::1); false for anything else,
// names included.
bool IsLoopbackAddress(const std::string& address);

}  // namespace tessera
