#include "gateway/HttpServer.h"

#include <CivetServer.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include "gateway/MapExport.h"
#include "gateway/Metrics.h"
#include "gateway/TilePath.h"
#include "gateway/TilePyramid.h"
#include "core/IntegerDivision.h"

namespace tessera {

namespace detail {
// gateway/web/index.html, generated into the build tree (gateway/CMakeLists.txt).
extern const unsigned char kViewerHtml[];
extern const std::size_t kViewerHtmlSize;
}  // namespace detail

namespace {

using Clock = std::chrono::steady_clock;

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
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  bool no_body = false;  // 304: headers only, no Content-Length
};

Response TextResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.body += '\n';
  return r;
}

void Send(mg_connection* conn, const Response& r, bool head_only) {
  std::vector<std::pair<std::string, std::string>> h;
  if (!r.no_body) {
    h.emplace_back("Content-Type", r.content_type);
    h.emplace_back("Content-Length", std::to_string(r.body.size()));
  }
  // The map changes under every URL, so a cached copy may be used only after asking
  // the server (If-None-Match), which answers 304 when it is still right.
  h.emplace_back("Cache-Control", "no-cache");
  h.insert(h.end(), r.headers.begin(), r.headers.end());
  if (mg_response_header_start(conn, r.status) >= 0) {
    for (const auto& [k, v] : h) mg_response_header_add(conn, k.c_str(), v.c_str(), -1);
    mg_response_header_send(conn);
  } else {
    // civetweb 1.15 refuses its header API on a connection that asked for a
    // WebSocket upgrade (a refused /ws): the head is written by hand, and the
    // connection closes after it.
    std::string head = "HTTP/1.1 " + std::to_string(r.status) + " " + mg_get_response_code_text(conn, r.status) + "\r\n";
    for (const auto& [k, v] : h) head += k + ": " + v + "\r\n";
    head += "Connection: close\r\n\r\n";
    mg_write(conn, head.data(), head.size());
  }
  if (!head_only && !r.no_body && !r.body.empty()) mg_write(conn, r.body.data(), r.body.size());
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

bool ValidTokenChars(const std::string& t) {
  for (unsigned char c : t) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '.' || c == '_' || c == '~' || c == '+' || c == '/' || c == '=';
    if (!ok) return false;
  }
  return true;
}

// Equal strings, in a time that depends on the lengths only (not on where they differ).
bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

uint64_t Fnv1a64(const std::vector<uint8_t>& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) {
    h ^= b;
    h *= 1099511628211ull;
  }
  return h;
}

std::string Hex64(uint64_t v) {
  char buf[17];
  for (int i = 15; i >= 0; --i, v >>= 4) buf[i] = "0123456789abcdef"[v & 15];
  buf[16] = '\0';
  return buf;
}

// If-None-Match: "*" or a comma-separated list of entity tags (weak comparison, as
// RFC 9110 asks for GET: a W/ prefix is ignored).
bool EtagMatches(std::string_view header, std::string_view etag) {
  size_t i = 0;
  while (i < header.size()) {
    while (i < header.size() && (header[i] == ' ' || header[i] == '\t' || header[i] == ',')) ++i;
    if (i >= header.size()) break;
    if (header[i] == '*') return true;
    if (header.substr(i, 2) == "W/") i += 2;
    if (i >= header.size() || header[i] != '"') return false;  // malformed: no match
    const size_t end = header.find('"', i + 1);
    if (end == std::string_view::npos) return false;
    if (header.substr(i, end + 1 - i) == etag) return true;
    i = end + 1;
  }
  return false;
}


nlohmann::json PyramidJson(const TilePyramid& p, double cell_m) {
  const MetreRect m = p.boundsM(cell_m);
  return {{"max_zoom", p.maxZoom()},
          {"tile_px", TilePyramid::kTilePx},
          {"cell_m", cell_m},
          {"origin_m", {m.min_x, m.max_y}},
          {"size_m", m.max_x - m.min_x}};
}

// Counted response codes (requests by code in /metrics).
constexpr int kCodes[] = {200, 304, 400, 401, 404, 405, 413, 500, 503};
constexpr size_t kNumCodes = sizeof kCodes / sizeof kCodes[0];

// What the router needs of a request (civetweb's request_info, copied).
struct RequestView {
  std::string_view method, path, query;
  const char* if_none_match = nullptr;
  const char* authorization = nullptr;
  const char* upgrade = nullptr;
  // Message framing (RFC 9112 section 6): how many Content-Length headers, the first
  // one's value, and whether Transfer-Encoding came.
  int content_length_headers = 0;
  std::string_view content_length;
  bool transfer_encoding = false;
};

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  in_addr v4{};
  if (inet_pton(AF_INET, address.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, address.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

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
  if (num_threads < 2 || num_threads > 256) {
    return MakeError(ErrorKind::kInvalidArgument, "num_threads " + std::to_string(num_threads) + " outside [2, 256]");
  }
  if (request_timeout_ms < 1 || keep_alive_timeout_ms < 0) {
    return MakeError(ErrorKind::kInvalidArgument, "request_timeout_ms must be positive, keep_alive_timeout_ms >= 0");
  }
  if (max_request_bytes < 1024 || max_request_bytes > (1 << 20)) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_request_bytes " + std::to_string(max_request_bytes) + " outside [1024, 1048576]");
  }
  if (!bearer_token.empty() && (bearer_token.size() < 16 || bearer_token.size() > 256 || !ValidTokenChars(bearer_token))) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "bearer_token must be 16 to 256 characters of A-Z a-z 0-9 - . _ ~ + / =");
  }
  if (bearer_token.empty() && !IsLoopbackAddress(bind_address)) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "bind_address '" + bind_address +
                         "' is not loopback: serving the map beyond this host needs a bearer_token");
  }
  if (max_websocket_clients < 0 || max_websocket_clients >= num_threads) {
    return MakeError(ErrorKind::kInvalidArgument, "max_websocket_clients " + std::to_string(max_websocket_clients) +
                                                      " must be in [0, num_threads)");
  }
  if (websocket_min_interval_ms < 1 || change_poll_interval_ms < 1 || websocket_max_tiles < 1) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "websocket_min_interval_ms, change_poll_interval_ms and websocket_max_tiles must be positive");
  }
  if (max_export_cells < 1) return MakeError(ErrorKind::kInvalidArgument, "max_export_cells must be positive");
  if (Status s = tile_cache.validate(); !s) return s;
  return tiles.validate();
}

struct HttpServer::Impl {
  Impl(HttpServerOptions o, const MapSource& s)
      : options(std::move(o)), source(s), started(Clock::now()), cache(options.tile_cache) {}
  ~Impl() { Stop(); }  // stop the threads before anything they use goes

  // ---- lifetime ----------------------------------------------------------------

  // civetweb 1.15's master thread sees the stop flag only when its poll on the
  // listening socket returns, which is every 2 s when idle; so mg_stop alone takes
  // up to 2 s. A connection to the port makes the poll return at once: poke it
  // until the stop has happened.
  void Stop() noexcept {
    {
      std::lock_guard lock(poller_mu);
      stopping = true;
    }
    poller_cv.notify_all();
    if (poller.joinable()) poller.join();
    if (!server) return;
    try {
      std::atomic<bool> stopped{false};
      std::thread stopper([&] {
        server->close();  // closes WebSockets too: their close handlers join their senders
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
  const Clock::time_point started;
  TileCache cache;
  LatencyHistogram latency;
  mutable std::atomic<uint64_t> requests{0}, tiles_served{0}, odd_paths{0}, civetweb_errors{0}, exports{0},
      ws_messages{0}, ws_dropped{0};
  std::array<std::atomic<uint64_t>, kNumCodes + 1> by_code{};  // last: other codes
  int port = 0;

  // ---- change tracking (the one place that polls the source) -------------------

  struct WsClient;
  std::mutex sync_mu;  // guards what follows, and the clients' registration
  std::atomic<uint64_t> synced_version{0};
  std::optional<TilePyramid> pyramid;  // as of synced_version
  std::map<const mg_connection*, std::shared_ptr<WsClient>> ws_clients;
  std::set<const mg_connection*> ws_admitted;  // upgrades admitted and not yet closed
  std::atomic<int> ws_reserved{0};            // ws_admitted.size(), readable without the lock

  // Brings the cache (and the WebSocket clients' pending changes) up to the
  // source's current version. Cheap when nothing changed: one version() call.
  // Returns the pyramid as of the synced version.
  TilePyramid sync() {
    std::lock_guard lock(sync_mu);
    const uint64_t from = synced_version.load();
    if (pyramid && source.version() == from) return *pyramid;
    const MapChanges ch = source.changesSince(from);
    const TilePyramid now = TilePyramid::FitAligned(source.bounds());
    const bool moved = !pyramid || !(*pyramid == now) || ch.everything;
    if (moved) {
      cache.clear(ch.version);
    } else if (!ch.regions.empty()) {
      // Many small regions: their bounding box is a cheaper, conservative stand-in.
      std::vector<CellBounds> regions = ch.regions;
      if (regions.size() > 64) {
        CellBounds all;
        for (const CellBounds& r : regions) all = Union(all, r);
        regions.assign(1, all);
      }
      cache.invalidate(now, regions, ch.version);
    }
    if (!ws_clients.empty() && (moved || !ch.regions.empty())) notifyClients(now, ch, moved);
    pyramid = now;
    synced_version = ch.version;
    return now;
  }

  // ---- WebSocket ---------------------------------------------------------------

  // One per connected client. Its own sender thread writes, so a client that does
  // not read blocks only itself (for at most civetweb's write timeout, then it is
  // cut); what waits to be sent is one coalesced tile set of at most
  // websocket_max_tiles, beyond which it becomes a "pyramid" message.
  struct WsClient {
    mg_connection* conn = nullptr;
    std::mutex mu;
    std::condition_variable cv;
    std::string hello;                      // sent first
    std::set<std::pair<int64_t, int64_t>> tiles;  // finest-zoom tiles changed, not yet sent
    bool reload = false;                    // send "pyramid" instead
    uint64_t version = 0;                   // newest version the pending state covers
    nlohmann::json pyramid_json;            // for "pyramid" messages
    int max_zoom = 0;
    bool closing = false, dead = false;
    std::thread sender;
  };

  void notifyClients(const TilePyramid& p, const MapChanges& ch, bool moved) {
    const int64_t n = TilePyramid::TilesPerSide(p.maxZoom());
    const int64_t span = TilePyramid::kTilePx;
    // The finest-zoom tiles the regions meet (computed once for all clients).
    std::set<std::pair<int64_t, int64_t>> tiles;
    bool overflow = moved;
    for (size_t i = 0; !overflow && i < ch.regions.size(); ++i) {
      const CellBounds& r = ch.regions[i];
      if (r.empty()) continue;
      const int64_t x0 = std::max<int64_t>(FloorDiv(r.min_x - p.originX(), span), 0);
      const int64_t x1 = std::min<int64_t>(FloorDiv(r.max_x - 1 - p.originX(), span), n - 1);
      const int64_t y0 = std::max<int64_t>(FloorDiv(p.originTop() - r.max_y, span), 0);
      const int64_t y1 = std::min<int64_t>(FloorDiv(p.originTop() - 1 - r.min_y, span), n - 1);
      if (x1 < x0 || y1 < y0) continue;
      if (static_cast<uint64_t>(x1 - x0 + 1) * static_cast<uint64_t>(y1 - y0 + 1) >
          static_cast<uint64_t>(options.websocket_max_tiles)) {
        overflow = true;
        break;
      }
      for (int64_t y = y0; y <= y1; ++y)
        for (int64_t x = x0; x <= x1; ++x) tiles.emplace(x, y);
      if (tiles.size() > static_cast<size_t>(options.websocket_max_tiles)) overflow = true;
    }
    const nlohmann::json pj = PyramidJson(p, source.cellSize());
    for (auto& [conn, c] : ws_clients) {
      {
        std::lock_guard lock(c->mu);
        c->version = ch.version;
        c->max_zoom = p.maxZoom();
        c->pyramid_json = pj;
        if (overflow) {
          c->reload = true;
        } else if (!c->reload) {
          c->tiles.insert(tiles.begin(), tiles.end());
          if (c->tiles.size() > static_cast<size_t>(options.websocket_max_tiles)) c->reload = true;
        }
        if (c->reload) c->tiles.clear();
      }
      c->cv.notify_all();
    }
  }

  void senderLoop(WsClient* c) {
    const auto interval = std::chrono::milliseconds(options.websocket_min_interval_ms);
    std::unique_lock lock(c->mu);
    std::string msg = std::move(c->hello);
    Clock::time_point last{};
    while (true) {
      if (!msg.empty()) {
        lock.unlock();
        const int n = mg_websocket_write(c->conn, MG_WEBSOCKET_OPCODE_TEXT, msg.data(), msg.size());
        lock.lock();
        last = Clock::now();
        msg.clear();
        if (n <= 0) {
          c->dead = true;
          ++ws_dropped;
          return;  // the connection's worker closes it when its read fails or times out
        }
        ++ws_messages;
      }
      c->cv.wait(lock, [&] { return c->closing || c->reload || !c->tiles.empty(); });
      if (c->closing) return;
      // At most one message per interval: wait out the rest of it (changes coalesce).
      if (c->cv.wait_until(lock, last + interval, [&] { return c->closing; })) return;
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
      msg = j.dump();
    }
  }

  static Impl* FromCbData(void* cbdata) { return static_cast<Impl*>(cbdata); }

  static int OnWsConnect(const mg_connection* conn, void* cbdata) {
    Impl* self = FromCbData(cbdata);
    // The authoritative admission (begin_request's check can race).
    std::lock_guard lock(self->sync_mu);
    if (static_cast<int>(self->ws_admitted.size()) >= self->options.max_websocket_clients) return 1;  // refused
    self->ws_admitted.insert(conn);
    self->ws_reserved = static_cast<int>(self->ws_admitted.size());
    return 0;
  }

  // Every connection's end: releases an admission whose WebSocket never got to its
  // close handler (a failed handshake).
  static void OnConnectionClose(const mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    if (ri == nullptr || ri->user_data == nullptr) return;
    auto* self = static_cast<Impl*>(const_cast<void*>(static_cast<const CivetServer*>(ri->user_data)->getUserContext()));
    if (self == nullptr) return;
    std::lock_guard lock(self->sync_mu);
    if (self->ws_admitted.erase(conn) > 0) self->ws_reserved = static_cast<int>(self->ws_admitted.size());
  }

  static void OnWsReady(mg_connection* conn, void* cbdata) {
    Impl* self = FromCbData(cbdata);
    auto c = std::make_shared<WsClient>();
    c->conn = conn;
    try {
      self->sync();
      std::lock_guard lock(self->sync_mu);
      // Registered under sync_mu: every change after hello's version reaches it.
      const TilePyramid cur = self->pyramid.value_or(TilePyramid::FitAligned({}));
      c->hello = nlohmann::json{{"type", "hello"},
                                {"version", self->synced_version.load()},
                                {"pyramid", PyramidJson(cur, self->source.cellSize())}}
                     .dump();
      c->sender = std::thread([self, raw = c.get()] { self->senderLoop(raw); });
      self->ws_clients.emplace(conn, c);
    } catch (...) {
      if (c->sender.joinable()) {
        {
          std::lock_guard l(c->mu);
          c->closing = true;
        }
        c->cv.notify_all();
        c->sender.join();
      }
    }
  }

  static int OnWsData(mg_connection*, int, char*, size_t, void*) {
    return 1;  // client messages are ignored; keep the connection
  }

  static void OnWsClose(const mg_connection* conn, void* cbdata) {
    Impl* self = FromCbData(cbdata);
    std::shared_ptr<WsClient> c;
    {
      std::lock_guard lock(self->sync_mu);
      const auto it = self->ws_clients.find(conn);
      if (it != self->ws_clients.end()) {
        c = it->second;
        self->ws_clients.erase(it);
      }
      self->ws_admitted.erase(conn);
      self->ws_reserved = static_cast<int>(self->ws_admitted.size());
    }
    if (!c) return;
    {
      std::lock_guard lock(c->mu);
      c->closing = true;
    }
    c->cv.notify_all();
    // The connection is reused once this returns: its sender must be gone.
    if (c->sender.joinable()) c->sender.join();
  }

  // The background thread: without it, WebSocket clients would hear of changes
  // only when some request happened to sync.
  std::mutex poller_mu;
  std::condition_variable poller_cv;
  bool stopping = false;
  std::thread poller;

  void pollLoop() {
    std::unique_lock lock(poller_mu);
    while (!poller_cv.wait_for(lock, std::chrono::milliseconds(options.change_poll_interval_ms),
                               [&] { return stopping; })) {
      lock.unlock();
      try {
        sync();
      } catch (...) {
        // A failing source is retried at the next poll.
      }
      lock.lock();
    }
  }

  // ---- requests ----------------------------------------------------------------

  // civetweb's "handle everything" hook: every well-formed request, every method,
  // comes here before civetweb's own routing, so nothing falls through to it
  // except an admitted WebSocket upgrade (return 0).
  static int OnBeginRequest(mg_connection* conn) {
    const auto t0 = Clock::now();
    const mg_request_info* ri = mg_get_request_info(conn);
    const auto* cs = static_cast<const CivetServer*>(ri->user_data);
    auto* self = static_cast<Impl*>(const_cast<void*>(cs->getUserContext()));
    const bool head = std::strcmp(ri->request_method, "HEAD") == 0;
    RequestView rq;
    rq.method = ri->request_method;
    // decode_url=no: this is the path exactly as sent.
    const char* raw = ri->local_uri_raw != nullptr ? ri->local_uri_raw : ri->local_uri;
    rq.path = raw != nullptr ? raw : "";
    rq.query = ri->query_string != nullptr ? ri->query_string : "";
    rq.if_none_match = mg_get_header(conn, "If-None-Match");
    rq.authorization = mg_get_header(conn, "Authorization");
    rq.upgrade = mg_get_header(conn, "Upgrade");
    for (int i = 0; i < ri->num_headers; ++i) {
      const mg_header& h = ri->http_headers[i];
      if (strcasecmp(h.name, "Content-Length") == 0) {
        if (rq.content_length_headers++ == 0) rq.content_length = h.value;
      } else if (strcasecmp(h.name, "Transfer-Encoding") == 0) {
        rq.transfer_encoding = true;
      }
    }
    Response r;
    bool upgrade = false;
    // No exception may cross into civetweb's C frames.
    try {
      r = self->handle(rq, &upgrade);
    } catch (const std::exception& e) {
      r = self->internalError(std::string("internal error: ") + e.what());
    } catch (...) {
      r = self->internalError("internal error");
    }
    if (upgrade) return 0;  // civetweb runs the WebSocket handlers
    self->count(r.status);
    Send(conn, r, head);
    self->latency.observe(std::chrono::duration<double>(Clock::now() - t0).count());
    return r.status;
  }

  static int OnHttpError(mg_connection* conn, int status, const char*) {
    // civetweb's own rejections (request head too large, timeouts, garbage): counted,
    // then civetweb sends its answer.
    const mg_request_info* ri = mg_get_request_info(conn);
    if (ri != nullptr && ri->user_data != nullptr) {
      auto* self = static_cast<Impl*>(const_cast<void*>(static_cast<const CivetServer*>(ri->user_data)->getUserContext()));
      if (self != nullptr) ++self->civetweb_errors;
    }
    (void)status;
    return 0;
  }

  void count(int status) {
    size_t i = 0;
    while (i < kNumCodes && kCodes[i] != status) ++i;
    ++by_code[i];
  }
  uint64_t counted(int status) const {
    for (size_t i = 0; i < kNumCodes; ++i)
      if (kCodes[i] == status) return by_code[i].load();
    return 0;
  }

  Response internalError(std::string what) const { return TextResponse(500, std::move(what)); }

  bool authorized(const RequestView& rq) const {
    if (options.bearer_token.empty()) return true;
    bool ok = false;
    if (rq.authorization != nullptr) {
      std::string_view a = rq.authorization;
      constexpr std::string_view kBearer = "Bearer ";
      if (a.size() > kBearer.size() && a.substr(0, kBearer.size()) == kBearer) {
        ok = ConstantTimeEquals(a.substr(kBearer.size()), options.bearer_token);
      }
    }
    if (!ok && !rq.query.empty()) {
      char buf[300];
      const std::string q(rq.query);
      const int n = mg_get_var(q.data(), q.size(), "token", buf, sizeof buf);
      if (n >= 0) ok = ConstantTimeEquals(std::string_view(buf, static_cast<size_t>(n)), options.bearer_token);
    }
    return ok;
  }

  // ?level=K: nullopt when absent, -1 when malformed.
  static std::optional<int> LevelParam(std::string_view query) {
    if (query.empty()) return std::nullopt;
    char buf[16];
    const std::string q(query);
    const int n = mg_get_var(q.data(), q.size(), "level", buf, sizeof buf);
    if (n == -1) return std::nullopt;
    int v = -1;
    if (n <= 0 || n > 2) return -1;
    for (int i = 0; i < n; ++i)
      if (buf[i] < '0' || buf[i] > '9') return -1;
    std::from_chars(buf, buf + n, v);
    return v <= 40 ? v : -1;
  }

  Response handle(const RequestView& rq, bool* upgrade) {
    ++requests;
    const std::string_view path = rq.path;
    if (path.find("..") != std::string_view::npos || path.find('%') != std::string_view::npos ||
        path.find('\\') != std::string_view::npos || path.find("//") != std::string_view::npos) {
      ++odd_paths;  // still routed: none of these matches a route, so they get 400 or 404
    }
    if (!authorized(rq)) {
      Response r = TextResponse(401, "unauthorized: send Authorization: Bearer <token> (or ?token=)");
      r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"tessera\"");
      return r;
    }
    if (rq.method != "GET" && rq.method != "HEAD") {
      Response r = TextResponse(405, "method not allowed: only GET and HEAD");
      r.headers.emplace_back("Allow", "GET, HEAD");
      return r;
    }
    // GET and HEAD carry no body here. One that says it has one, or two lengths (the
    // request-smuggling pair a proxy in front may read differently), is refused
    // rather than answered: what follows on the connection would be ambiguous.
    if (rq.content_length_headers > 1 || (rq.content_length_headers == 1 && rq.transfer_encoding))
      return TextResponse(400, "bad request: conflicting Content-Length / Transfer-Encoding headers");
    if (rq.transfer_encoding || (rq.content_length_headers == 1 && rq.content_length != "0"))
      return TextResponse(400, "bad request: GET and HEAD take no body");
    constexpr std::string_view kTiles = "/tiles/";
    if (path.substr(0, kTiles.size()) == kTiles || path == "/tiles") {
      const std::optional<TileAddress> t =
          path == "/tiles" ? std::nullopt : ParseTilePath(path.substr(kTiles.size()));
      if (!t) return TextResponse(400, "bad tile path: expected /tiles/{z}/{x}/{y}.png with decimal z, x, y");
      return tile(t->z, t->x, t->y, rq.if_none_match);
    }
    if (path == "/map.yaml" || path == "/map.pgm" || path == "/map.png") return mapExport(path, rq.query);
    if (path == "/ws") {
      if (rq.upgrade == nullptr || strcasecmp(rq.upgrade, "websocket") != 0) {
        return TextResponse(400, "/ws is a WebSocket: send Upgrade: websocket");
      }
      if (ws_reserved.load() >= options.max_websocket_clients) {
        return TextResponse(503, "too many WebSocket clients (" + std::to_string(options.max_websocket_clients) + ")");
      }
      *upgrade = true;
      return {};
    }
    if (path == "/api/status") return statusJson();
    if (path == "/metrics") return metrics();
    if (path == "/" || path == "/index.html") {
      Response r;
      r.content_type = "text/html; charset=utf-8";
      r.body.assign(reinterpret_cast<const char*>(detail::kViewerHtml), detail::kViewerHtmlSize);
      return r;
    }
    return TextResponse(404, "not found");
  }

  Response tile(int z, int x, int y, const char* if_none_match) {
    const TilePyramid p = sync();
    const uint64_t version = synced_version.load();  // read before the render: see TileCache.h
    if (auto cells = p.tileCells(z, x, y); !cells) {
      return TextResponse(404, "tile not in the pyramid: " + cells.error().message);
    }
    const TileKey key{p.maxZoom(), p.originX(), p.originTop(), z, x, y};
    std::shared_ptr<const CachedTile> t = cache.find(key);
    if (!t) {
      auto rendered = renderOnce(key, p, version);
      if (!rendered.ok()) return rendered.error();
      t = *rendered;
    }
    Response r;
    r.headers.emplace_back("ETag", t->etag);
    if (if_none_match != nullptr && EtagMatches(if_none_match, t->etag)) {
      r.status = 304;
      r.no_body = true;
      return r;
    }
    ++tiles_served;
    r.content_type = "image/png";
    r.body = t->png;
    return r;
  }

  // One render per tile at a time: concurrent misses of the same tile (a hot tile
  // just invalidated) wait for the first render instead of repeating it.
  struct Flight {
    std::mutex mu;
    std::condition_variable cv;
    uint64_t version = 0;  // the map version the render started from
    bool done = false;
    std::shared_ptr<const CachedTile> tile;
    std::optional<Response> error;
  };
  std::mutex flights_mu;
  std::unordered_map<TileKey, std::shared_ptr<Flight>, TileKeyHash> flights;

  struct RenderResult {
    std::shared_ptr<const CachedTile> tile;
    std::optional<Response> failure;
    bool ok() const { return tile != nullptr; }
    Response error() const { return *failure; }
    const std::shared_ptr<const CachedTile>& operator*() const { return tile; }
  };

  RenderResult renderOnce(const TileKey& key, const TilePyramid& p, uint64_t version) {
    std::shared_ptr<Flight> f;
    bool leader = false;
    {
      std::lock_guard lock(flights_mu);
      auto& slot = flights[key];
      if (!slot) {
        slot = std::make_shared<Flight>();
        slot->version = version;
        leader = true;
      } else if (slot->version < version) {
        // That render started before a change this request has seen: not joined.
        return render(key, p, version);
      }
      f = slot;
    }
    if (!leader) {
      std::unique_lock lock(f->mu);
      f->cv.wait(lock, [&] { return f->done; });
      if (f->tile) return {f->tile, std::nullopt};
      return {nullptr, f->error};
    }
    RenderResult out = render(key, p, version);
    {
      std::lock_guard lock(flights_mu);
      flights.erase(key);
    }
    {
      std::lock_guard lock(f->mu);
      f->tile = out.tile;
      f->error = out.failure;
      f->done = true;
    }
    f->cv.notify_all();
    return out;
  }

  RenderResult render(const TileKey& key, const TilePyramid& p, uint64_t version) {
    try {
      auto indices = RenderTileIndices(source, p, key.z, key.x, key.y);
      if (!indices) {
        if (indices.error().kind == ErrorKind::kOutOfRange) {
          return {nullptr, TextResponse(404, "tile not in the pyramid: " + indices.error().message)};
        }
        return {nullptr, internalError(indices.error().ToString())};
      }
      auto png = EncodeTilePng(*indices, options.tiles);
      if (!png) return {nullptr, internalError(png.error().ToString())};
      auto fresh = std::make_shared<CachedTile>();
      // A hash of the bytes: equal tiles keep their tag across re-renders, evictions
      // and restarts, so a revalidation costs a 304 wherever nothing changed.
      fresh->etag = "\"" + Hex64(Fnv1a64(*png)) + "\"";
      fresh->png.assign(png->begin(), png->end());
      cache.insert(key, fresh, version);
      return {fresh, std::nullopt};
    } catch (const std::exception& e) {
      return {nullptr, internalError(std::string("internal error: ") + e.what())};
    }
  }

  std::mutex export_mu;  // one export at a time: memory stays bounded

  Response mapExport(std::string_view path, std::string_view query) {
    const std::optional<int> level = LevelParam(query);
    if (level && *level < 0) return TextResponse(400, "bad level: expected ?level=K with K a decimal in [0, 40]");
    MapExportOptions eo;
    eo.level = level.value_or(0);
    eo.max_cells = options.max_export_cells;
    std::lock_guard lock(export_mu);
    auto plan = PlanMapExport(source, eo);
    if (!plan) {
      if (plan.error().kind == ErrorKind::kOutOfRange) return TextResponse(413, plan.error().message);
      return TextResponse(400, plan.error().message);
    }
    Response r;
    r.headers.emplace_back("X-Map-Version", std::to_string(plan->version));
    if (path == "/map.yaml") {
      r.content_type = "application/yaml";
      r.body = MapYaml(*plan, "map.pgm");
    } else if (path == "/map.pgm") {
      auto pgm = MapPgm(source, *plan);
      if (!pgm) return internalError(pgm.error().ToString());
      r.content_type = "image/x-portable-graymap";
      r.body = std::move(*pgm);
    } else {
      auto png = MapPng(source, *plan, options.tiles);
      if (!png) return internalError(png.error().ToString());
      r.content_type = "image/png";
      r.body.assign(png->begin(), png->end());
    }
    ++exports;
    return r;
  }

  nlohmann::json gatewayJson() const {
    const double uptime = std::chrono::duration<double>(Clock::now() - started).count();
    return {{"requests", requests.load()},
            {"tiles_served", tiles_served.load()},
            {"not_modified", counted(304)},
            {"bad_requests", counted(400)},
            {"unauthorized", counted(401)},
            {"not_found", counted(404)},
            {"method_not_allowed", counted(405)},
            {"too_large", counted(413)},
            {"unavailable", counted(503)},
            {"internal_errors", counted(500)},
            {"odd_paths", odd_paths.load()},
            {"civetweb_errors", civetweb_errors.load()},
            {"exports", exports.load()},
            {"uptime_s", uptime}};
  }

  Response statusJson() {
    using nlohmann::json;
    const TilePyramid p = sync();
    const double cell_m = source.cellSize();
    const CellBounds bounds = source.bounds();
    json j;
    j["gateway"] = gatewayJson();
    j["pyramid"] = PyramidJson(p, cell_m);
    j["map"] = {{"version", source.version()}};
    j["map"]["bounds_m"] = bounds.empty() ? json(nullptr)
                                          : json{bounds.min_x * cell_m, bounds.min_y * cell_m,
                                                 bounds.max_x * cell_m, bounds.max_y * cell_m};
    const TileCacheStats cs = cache.stats();
    j["tile_cache"] = {{"hits", cs.hits},       {"misses", cs.misses},     {"entries", cs.entries},
                       {"bytes", cs.bytes},     {"max_bytes", options.tile_cache.max_bytes},
                       {"evictions", cs.evictions}, {"invalidations", cs.invalidations}};
    j["websocket"] = {{"clients", std::max(ws_reserved.load(), 0)},
                      {"messages", ws_messages.load()},
                      {"dropped", ws_dropped.load()}};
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

  Response metrics() {
    PrometheusText m;
    m.family("tessera_http_requests_total", "counter", "HTTP requests answered by the gateway, by status code.");
    for (size_t i = 0; i < kNumCodes; ++i)
      m.sample("tessera_http_requests_total", static_cast<double>(by_code[i].load()),
               {{"code", std::to_string(kCodes[i])}});
    m.sample("tessera_http_requests_total", static_cast<double>(by_code[kNumCodes].load()), {{"code", "other"}});
    m.family("tessera_http_rejected_total", "counter",
             "Requests civetweb rejected before routing (head too large, timed out, malformed).");
    m.sample("tessera_http_rejected_total", static_cast<double>(civetweb_errors.load()));
    m.family("tessera_http_odd_paths_total", "counter", "Paths with .., %, \\ or // (all answered 400 or 404).");
    m.sample("tessera_http_odd_paths_total", static_cast<double>(odd_paths.load()));
    m.family("tessera_tiles_served_total", "counter", "Tiles answered 200 (cache hits included).");
    m.sample("tessera_tiles_served_total", static_cast<double>(tiles_served.load()));
    m.family("tessera_map_exports_total", "counter", "Whole-map exports answered 200.");
    m.sample("tessera_map_exports_total", static_cast<double>(exports.load()));
    const TileCacheStats cs = cache.stats();
    m.family("tessera_tile_cache_hits_total", "counter", "Tile requests served from the tile cache.");
    m.sample("tessera_tile_cache_hits_total", static_cast<double>(cs.hits));
    m.family("tessera_tile_cache_misses_total", "counter", "Tile requests that rendered the tile.");
    m.sample("tessera_tile_cache_misses_total", static_cast<double>(cs.misses));
    m.family("tessera_tile_cache_bytes", "gauge", "Encoded bytes held by the tile cache.");
    m.sample("tessera_tile_cache_bytes", static_cast<double>(cs.bytes));
    m.family("tessera_websocket_clients", "gauge", "WebSocket clients connected.");
    m.sample("tessera_websocket_clients", static_cast<double>(std::max(ws_reserved.load(), 0)));
    m.family("tessera_websocket_messages_total", "counter", "WebSocket messages sent.");
    m.sample("tessera_websocket_messages_total", static_cast<double>(ws_messages.load()));
    m.family("tessera_websocket_dropped_total", "counter", "WebSocket clients cut because a send failed.");
    m.sample("tessera_websocket_dropped_total", static_cast<double>(ws_dropped.load()));
    m.family("tessera_map_version", "gauge", "The map source's version.");
    m.sample("tessera_map_version", static_cast<double>(source.version()));
    m.family("tessera_http_request_duration_seconds", "histogram", "Time to answer a request (routed ones).");
    m.histogram("tessera_http_request_duration_seconds", latency.snapshot());
    // The source's sample counters, wherever in its status (top level or one object
    // down) they are.
    const nlohmann::json st = source.status();
    std::map<std::string, double> samples;
    const auto pick = [&](const nlohmann::json& o) {
      if (!o.is_object()) return;
      for (const char* k : {"samples_received", "samples_fused", "samples_dropped", "samples_rejected"}) {
        const auto it = o.find(k);
        if (it != o.end() && it->is_number() && !samples.count(k)) samples[k] = it->get<double>();
      }
    };
    pick(st);
    if (st.is_object())
      for (const auto& [k, v] : st.items()) pick(v);
    for (const auto& [k, v] : samples) {
      const std::string name = "tessera_" + k + "_total";
      m.family(name, "counter", "The map source's " + k + " (from its status).");
      m.sample(name, v);
    }
    Response r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = m.text();
    return r;
  }

  std::unique_ptr<CivetServer> server;  // last: destroyed first
};

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() = default;

Expected<std::unique_ptr<HttpServer>> HttpServer::Start(HttpServerOptions options, const MapSource& source) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>(std::move(options), source);
  const std::string listen = ListenSpec(impl->options);
  const HttpServerOptions& o = impl->options;
  const std::vector<std::string> civet_options = {
      "listening_ports", listen,
      "num_threads", std::to_string(o.num_threads),
      "request_timeout_ms", std::to_string(o.request_timeout_ms),
      "enable_keep_alive", "yes",
      "keep_alive_timeout_ms", std::to_string(o.keep_alive_timeout_ms),
      "max_request_size", std::to_string(o.max_request_bytes),
      // The router wants the path as sent: no %-decoding, so %2e%2e and %2f stay text.
      "decode_url", "no",
      // The head and the body go out as two writes: without TCP_NODELAY, Nagle holds
      // the body until the client's delayed ACK (~40 ms per kept-alive request).
      "tcp_nodelay", "1",
      // Without pings civetweb closes a WebSocket whose client sends nothing for
      // websocket_timeout_ms; viewers only listen.
      "enable_websocket_ping_pong", "yes",
      "websocket_timeout_ms", std::to_string(std::max(o.request_timeout_ms, 1000)),
  };
  CivetCallbacks callbacks;
  callbacks.begin_request = &Impl::OnBeginRequest;
  callbacks.log_message = &OnLogMessage;
  callbacks.http_error = &Impl::OnHttpError;
  callbacks.connection_close = &Impl::OnConnectionClose;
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
  mg_set_websocket_handler(const_cast<mg_context*>(impl->server->getContext()), "/ws", &Impl::OnWsConnect, &Impl::OnWsReady, &Impl::OnWsData,
                           &Impl::OnWsClose, impl.get());
  impl->sync();
  Impl* raw = impl.get();
  impl->poller = std::thread([raw] { raw->pollLoop(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

int HttpServer::port() const { return impl_->port; }

HttpCounters HttpServer::counters() const {
  const Impl& i = *impl_;
  HttpCounters c;
  c.requests = i.requests.load();
  c.tiles_served = i.tiles_served.load();
  c.not_modified = i.counted(304);
  c.bad_requests = i.counted(400);
  c.unauthorized = i.counted(401);
  c.not_found = i.counted(404);
  c.method_not_allowed = i.counted(405);
  c.too_large = i.counted(413);
  c.unavailable = i.counted(503);
  c.internal_errors = i.counted(500);
  c.odd_paths = i.odd_paths.load();
  c.civetweb_errors = i.civetweb_errors.load();
  c.exports = i.exports.load();
  c.websocket_clients = static_cast<uint64_t>(std::max(i.ws_reserved.load(), 0));
  c.websocket_messages = i.ws_messages.load();
  c.websocket_dropped = i.ws_dropped.load();
  return c;
}

TileCacheStats HttpServer::tileCacheStats() const { return impl_->cache.stats(); }

}  // namespace tessera
