#include "gateway/HttpServer.h"

#include <CivetServer.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cstring>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "gateway/TilePath.h"
#include "gateway/TilePyramid.h"

namespace tessera {

namespace detail {
// gateway/web/index.html, generated into the build tree (gateway/CMakeLists.txt).
extern const unsigned char kViewerHtml[];
extern const std::size_t kViewerHtmlSize;
}  // namespace detail

namespace {

// civetweb reports through log_message; a library never prints, so messages are
// dropped, except that the thread running Start collects them to explain a
// failed bind (civetweb logs it on the calling thread, inside mg_start).
thread_local std::string* t_start_log = nullptr;

int OnLogMessage(const mg_connection*, const char* message) {
  if (t_start_log != nullptr && message != nullptr) {
    if (!t_start_log->empty()) *t_start_log += "; ";
    *t_start_log += message;
  }
  return 1;  // non-zero: civetweb logs nothing itself
}

struct Response {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  bool allow_header = false;  // "Allow: GET, HEAD" on 405
};

Response TextResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.body += '\n';
  return r;
}

void Send(mg_connection* conn, const Response& r, bool head_only) {
  mg_response_header_start(conn, r.status);
  mg_response_header_add(conn, "Content-Type", r.content_type.c_str(), -1);
  mg_response_header_add(conn, "Content-Length", std::to_string(r.body.size()).c_str(), -1);
  // The map changes under every URL, so nothing may be served from a cache unchecked.
  mg_response_header_add(conn, "Cache-Control", "no-cache", -1);
  if (r.allow_header) mg_response_header_add(conn, "Allow", "GET, HEAD", -1);
  mg_response_header_send(conn);
  if (!head_only && !r.body.empty()) mg_write(conn, r.body.data(), r.body.size());
}

bool IsNumericAddress(const std::string& a, bool* is_v6) {
  unsigned char buf[sizeof(struct in6_addr)];
  if (inet_pton(AF_INET, a.c_str(), buf) == 1) {
    *is_v6 = false;
    return true;
  }
  if (inet_pton(AF_INET6, a.c_str(), buf) == 1) {
    *is_v6 = true;
    return true;
  }
  return false;
}

// civetweb's listening_ports syntax: "addr:port", IPv6 in brackets.
std::string ListenSpec(const HttpServerOptions& o) {
  bool v6 = false;
  IsNumericAddress(o.bind_address, &v6);
  return (v6 ? "[" + o.bind_address + "]" : o.bind_address) + ":" + std::to_string(o.port);
}

}  // namespace

Status HttpServerOptions::validate() const {
  bool v6 = false;
  if (!IsNumericAddress(bind_address, &v6)) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "bind_address '" + bind_address + "' is not a numeric IPv4 or IPv6 address");
  }
  // Debian 12's civetweb is built without IPv6: say so rather than fail at bind.
  if (v6 && mg_check_feature(MG_FEATURES_IPV6) == 0) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "bind_address '" + bind_address + "' is IPv6, and this civetweb build has no IPv6");
  }
  if (port < 0 || port > 65535) {
    return MakeError(ErrorKind::kInvalidArgument, "port " + std::to_string(port) + " outside [0, 65535]");
  }
  if (num_threads < 1 || num_threads > 256) {
    return MakeError(ErrorKind::kInvalidArgument, "num_threads " + std::to_string(num_threads) + " outside [1, 256]");
  }
  if (request_timeout_ms < 1) {
    return MakeError(ErrorKind::kInvalidArgument, "request_timeout_ms must be positive");
  }
  return tiles.validate();
}

struct HttpServer::Impl {
  Impl(HttpServerOptions o, const MapSource& s)
      : options(std::move(o)), source(s), started(std::chrono::steady_clock::now()) {}
  ~Impl() { Stop(); }  // stop the workers before anything they use goes

  // civetweb 1.15's master thread sees the stop flag only when its poll on the
  // listening socket returns, which is every 2 s when idle; so mg_stop alone takes
  // up to 2 s. A connection to the port makes the poll return at once: poke it
  // until the stop has happened.
  void Stop() noexcept {
    if (!server) return;
    try {
      std::atomic<bool> stopped{false};
      std::thread stopper([&] {
        server->close();
        stopped = true;
      });
      while (!stopped) {
        PokeListener();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      stopper.join();
    } catch (...) {
      // No thread to spare: the plain, slower stop below.
    }
    server.reset();
  }

  void PokeListener() const noexcept {
    bool v6 = false;
    IsNumericAddress(options.bind_address, &v6);
    const int fd = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return;
    if (v6) {
      sockaddr_in6 a{};
      a.sin6_family = AF_INET6;
      a.sin6_port = htons(static_cast<uint16_t>(port));
      inet_pton(AF_INET6, options.bind_address.c_str(), &a.sin6_addr);
      if (IN6_IS_ADDR_UNSPECIFIED(&a.sin6_addr)) a.sin6_addr = in6addr_loopback;
      (void)::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
    } else {
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<uint16_t>(port));
      inet_pton(AF_INET, options.bind_address.c_str(), &a.sin_addr);
      if (a.sin_addr.s_addr == htonl(INADDR_ANY)) a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      (void)::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
    }
    ::close(fd);
  }

  const HttpServerOptions options;
  const MapSource& source;
  const std::chrono::steady_clock::time_point started;
  mutable std::atomic<uint64_t> requests{0}, tiles_served{0}, bad_requests{0}, not_found{0},
      method_not_allowed{0}, internal_errors{0};
  int port = 0;
  std::unique_ptr<CivetServer> server;  // last: destroyed first

  // civetweb's "handle everything" hook: every well-formed request, every method,
  // comes here before civetweb's own routing, so nothing falls through to it.
  static int OnBeginRequest(mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    const auto* cs = static_cast<const CivetServer*>(ri->user_data);
    const auto* self = static_cast<const Impl*>(cs->getUserContext());
    const bool head = std::strcmp(ri->request_method, "HEAD") == 0;
    Response r;
    // No exception may cross into civetweb's C frames.
    try {
      r = self->handle(*ri);
    } catch (const std::exception& e) {
      r = self->internalError(std::string("internal error: ") + e.what());
    } catch (...) {
      r = self->internalError("internal error");
    }
    Send(conn, r, head);
    return r.status;
  }

  Response internalError(std::string what) const {
    ++internal_errors;
    return TextResponse(500, std::move(what));
  }

  Response handle(const mg_request_info& ri) const {
    ++requests;
    const std::string_view method = ri.request_method;
    if (method != "GET" && method != "HEAD") {
      ++method_not_allowed;
      Response r = TextResponse(405, "method not allowed: only GET and HEAD");
      r.allow_header = true;
      return r;
    }
    // The decoded path as sent, not civetweb's cleaned one: "/tiles/1//2/3.png"
    // stays malformed rather than being quietly normalised.
    const char* raw = ri.local_uri_raw != nullptr ? ri.local_uri_raw : ri.local_uri;
    const std::string_view path = raw != nullptr ? raw : "";
    constexpr std::string_view kTiles = "/tiles/";
    if (path.substr(0, kTiles.size()) == kTiles || path == "/tiles") {
      const std::optional<TileAddress> t =
          path == "/tiles" ? std::nullopt : ParseTilePath(path.substr(kTiles.size()));
      if (!t) {
        ++bad_requests;
        return TextResponse(400, "bad tile path: expected /tiles/{z}/{x}/{y}.png with decimal z, x, y");
      }
      return tile(t->z, t->x, t->y);
    }
    if (path == "/api/status") return statusJson();
    if (path == "/" || path == "/index.html") {
      Response r;
      r.content_type = "text/html; charset=utf-8";
      r.body.assign(reinterpret_cast<const char*>(detail::kViewerHtml), detail::kViewerHtmlSize);
      return r;
    }
    ++not_found;
    return TextResponse(404, "not found");
  }

  Response tile(int z, int x, int y) const {
    Expected<std::vector<uint8_t>> indices = MakeError(ErrorKind::kEnvironment, "map source ran nothing");
    source.withGrid([&](const WorldGrid& grid) {
      indices = RenderTileIndices(grid, TilePyramid::FitTo(grid.bounds()), z, x, y);
    });
    if (!indices) {
      if (indices.error().kind == ErrorKind::kOutOfRange) {
        ++not_found;
        return TextResponse(404, "tile not in the pyramid: " + indices.error().message);
      }
      return internalError(indices.error().ToString());
    }
    // Encoding needs no grid: done after the source's lock is released.
    auto png = EncodeTilePng(*indices, options.tiles);
    if (!png) return internalError(png.error().ToString());
    ++tiles_served;
    Response r;
    r.content_type = "image/png";
    r.body.assign(png->begin(), png->end());
    return r;
  }

  Response statusJson() const {
    using nlohmann::json;
    const double uptime =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::optional<TilePyramid> pyramid;
    CellBounds bounds;
    double cell_m = 0;
    size_t chunks = 0;
    uint64_t known = 0;
    source.withGrid([&](const WorldGrid& grid) {
      bounds = grid.bounds();
      pyramid = TilePyramid::FitTo(bounds);
      cell_m = grid.cellSize();
      chunks = grid.chunkCount();
      grid.forEachChunk([&](const ChunkKey&, const WorldGrid::Chunk& c) {
        for (float v : c) known += (v == v) ? 1 : 0;  // v == v: not NaN
      });
    });
    json j;
    j["gateway"] = {{"requests", requests.load()},
                    {"tiles_served", tiles_served.load()},
                    {"bad_requests", bad_requests.load()},
                    {"not_found", not_found.load()},
                    {"method_not_allowed", method_not_allowed.load()},
                    {"internal_errors", internal_errors.load()},
                    {"uptime_s", uptime}};
    if (pyramid) {
      const MetreRect m = pyramid->boundsM(cell_m);
      j["pyramid"] = {{"max_zoom", pyramid->maxZoom()},
                      {"tile_px", TilePyramid::kTilePx},
                      {"cell_m", cell_m},
                      {"origin_m", {m.min_x, m.max_y}},
                      {"size_m", m.max_x - m.min_x}};
    }
    j["map"] = {{"chunks", chunks}, {"known_cells", known}};
    j["map"]["bounds_m"] = bounds.empty() ? json(nullptr)
                                          : json{bounds.min_x * cell_m, bounds.min_y * cell_m,
                                                 bounds.max_x * cell_m, bounds.max_y * cell_m};
    // Outside withGrid: the source may take the same lock for its status.
    json extra = source.status();
    if (extra.is_object()) {
      // The source adds keys; where it names one of ours, ours stand (they describe
      // what this server serves) and its object fields join ours.
      for (auto& [key, value] : extra.items()) {
        if (!j.contains(key)) {
          j[key] = value;
        } else if (j[key].is_object() && value.is_object()) {
          for (auto& [k2, v2] : value.items()) {
            if (!j[key].contains(k2)) j[key][k2] = v2;
          }
        }
      }
    } else if (!extra.is_null()) {
      j["source"] = extra;
    }
    Response r;
    r.content_type = "application/json";
    // replace: a source string with bad UTF-8 must not fail the whole status.
    r.body = j.dump(-1, ' ', false, json::error_handler_t::replace);
    return r;
  }
};

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() = default;

Expected<std::unique_ptr<HttpServer>> HttpServer::Start(HttpServerOptions options, const MapSource& source) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>(std::move(options), source);
  const std::string listen = ListenSpec(impl->options);
  const std::vector<std::string> civet_options = {
      "listening_ports", listen,
      "num_threads", std::to_string(impl->options.num_threads),
      "request_timeout_ms", std::to_string(impl->options.request_timeout_ms),
  };
  CivetCallbacks callbacks;
  callbacks.begin_request = &Impl::OnBeginRequest;
  callbacks.log_message = &OnLogMessage;
  // No log_access callback: with one (or an access_log_file) civetweb formats an
  // access line per request with localtime(), which races with the gmtime() of
  // other workers' Date headers.

  std::string log;
  t_start_log = &log;
  std::string failure;
  try {
    impl->server = std::make_unique<CivetServer>(civet_options, &callbacks, impl.get());
  } catch (const std::exception& e) {
    failure = log.empty() ? e.what() : log;
  }
  t_start_log = nullptr;
  if (!failure.empty()) {
    return MakeError(ErrorKind::kEnvironment, "cannot listen on " + listen + ": " + failure);
  }
  mg_server_port ports[4] = {};
  const int n = mg_get_server_ports(impl->server->getContext(), 4, ports);
  if (n < 1 || ports[0].port <= 0) {
    return MakeError(ErrorKind::kEnvironment, "civetweb reports no listening port for " + listen);
  }
  impl->port = ports[0].port;
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

int HttpServer::port() const { return impl_->port; }

HttpCounters HttpServer::counters() const {
  HttpCounters c;
  c.requests = impl_->requests.load();
  c.tiles_served = impl_->tiles_served.load();
  c.bad_requests = impl_->bad_requests.load();
  c.not_found = impl_->not_found.load();
  c.method_not_allowed = impl_->method_not_allowed.load();
  c.internal_errors = impl_->internal_errors.load();
  return c;
}

}  // namespace tessera
