#pragma once
// The gateway's HTTP server (adapter over civetweb): XYZ PNG tiles, a JSON status
// and the embedded viewer page, all read through a MapSource.
//
// Routes (GET and HEAD only; any other method -> 405 with "Allow: GET, HEAD"):
//   /tiles/{z}/{x}/{y}.png  200 image/png, Cache-Control: no-cache. The pyramid is
//                           TilePyramid::FitTo(grid.bounds()) at request time.
//                           Malformed path (non-decimal, signs, extra or empty
//                           segments, numbers beyond int) -> 400; well-formed but
//                           outside the pyramid -> 404. A query string is ignored
//                           (viewers use one to bust caches).
//   /api/status             200 application/json: "gateway" (counters, uptime_s),
//                           "pyramid" (max_zoom, tile_px, cell_m, origin_m = the
//                           top-left corner [x, y] in metres, size_m = the square's
//                           side), "map" (chunks, known_cells, bounds_m = chunk
//                           bounds [min_x, min_y, max_x, max_y] or null), plus the
//                           MapSource's top-level keys. Where the source names one
//                           of these three, the server's fields stand and the
//                           source's other fields join that object.
//   /, /index.html          200 text/html: the viewer (gateway/web/index.html,
//                           embedded at build time).
//   anything else           404.
// Errors carry a short text/plain body. Requests civetweb itself rejects before
// routing (garbage request lines, unknown methods) get civetweb's 400 and are not
// counted here.
#include <cstdint>
#include <memory>
#include <string>

#include "core/Expected.h"
#include "gateway/MapSource.h"
#include "gateway/TileRenderer.h"

namespace tessera {

struct HttpServerOptions {
  std::string bind_address = "127.0.0.1";  // numeric IPv4 ("0.0.0.0": all); IPv6 where civetweb has it
  int port = 8080;                         // 0: the system picks a free port (see port())
  int num_threads = 4;                     // civetweb workers = concurrent connections
  int request_timeout_ms = 10000;          // a stalled client frees its worker after this
  TileRenderOptions tiles;
  Status validate() const;
};

struct HttpCounters {
  uint64_t requests = 0;  // every request routed by the server (all outcomes)
  uint64_t tiles_served = 0;
  uint64_t bad_requests = 0;        // 400
  uint64_t not_found = 0;           // 404
  uint64_t method_not_allowed = 0;  // 405
  uint64_t internal_errors = 0;     // 500 (a tile that failed to encode, ...)
};

class HttpServer {
 public:
  // Binds and starts the workers. kInvalidArgument for bad options, kEnvironment
  // (with the address and port) when the port cannot be bound. `source` must
  // outlive the server.
  static Expected<std::unique_ptr<HttpServer>> Start(HttpServerOptions options, const MapSource& source);
  ~HttpServer();  // stops civetweb: joins the workers, closes the port
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const;  // the bound port (the chosen one when options.port was 0)
  HttpCounters counters() const;

 private:
  struct Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
