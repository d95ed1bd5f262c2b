#include "gateway/HttpServer.h"

#include <CivetServer.h>
#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <exception>
#include <thread>
#include <utility>
#include <vector>

#include "gateway/http/BearerAuth.h"
#include "gateway/http/ChangePoller.h"
#include "gateway/http/EarlyRefusal.h"
#include "gateway/http/ListenAddress.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/Request.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Response.h"
#include "gateway/http/Router.h"
#include "gateway/http/WebSocketFeed.h"

namespace tessera {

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
  if (!http::IsNumericAddress(bind_address, &v6)) {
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
  if (!bearer_token.empty() &&
      (bearer_token.size() < 16 || bearer_token.size() > 256 || !http::BearerAuth::ValidTokenChars(bearer_token))) {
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

// The server's parts, and civetweb's callbacks into them. The routes and their
// endpoints are gateway/http/.
struct HttpServer::Impl {
  Impl(HttpServerOptions o, const MapSource& s)
      : options(std::move(o)),
        source(s),
        started(Clock::now()),
        cache(options.tile_cache),
        feed(options, source),
        sync(source, cache, feed),
        router(options, source, cache, sync, counters, feed, started) {}
  ~Impl() { Stop(); }  // stop the threads before anything they use goes

  // civetweb 1.15's master thread sees the stop flag only when its poll on the
  // listening socket returns, which is every 2 s when idle; so mg_stop alone takes
  // up to 2 s. A connection to the port makes the poll return at once: poke it
  // until the stop has happened.
  void Stop() noexcept {
    poller.stop();
    feed.stopReaders();
    if (!server) return;
    try {
      std::atomic<bool> stopped{false};
      std::thread stopper([&] {
        server->close();  // closes WebSockets too: their close handlers join their senders
        stopped = true;
      });
      while (!stopped) {
        http::PokeListener(options.bind_address, port);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      stopper.join();
    } catch (...) {
      // No thread to spare: the plain, slower stop below.
    }
    server.reset();
  }

  static Impl* FromConnection(const mg_connection* conn) {
    const mg_request_info* ri = mg_get_request_info(conn);
    if (ri == nullptr || ri->user_data == nullptr) return nullptr;
    return static_cast<Impl*>(const_cast<void*>(static_cast<const CivetServer*>(ri->user_data)->getUserContext()));
  }

  // civetweb's "handle everything" hook: every well-formed request, every method,
  // comes here before civetweb's own routing, so nothing falls through to it
  // except an admitted WebSocket upgrade (return 0).
  static int OnBeginRequest(mg_connection* conn) {
    const auto t0 = Clock::now();
    Impl* self = FromConnection(conn);
    const http::Request rq = http::ReadRequest(conn);
    const char* target = mg_get_request_info(conn)->request_uri;
    const bool origin_form = target != nullptr && http::IsOriginForm(target);
    const bool head = rq.method == "HEAD";
    http::Response r;
    bool upgrade = false;
    // No exception may cross into civetweb's C frames.
    try {
      r = self->router.handle(rq, &upgrade);
    } catch (const std::exception& e) {
      r = http::InternalError(std::string("internal error: ") + e.what());
    } catch (...) {
      r = http::InternalError("internal error");
    }
    if (!origin_form) {
      // An absolute URI for this server: answered here, and the connection closes
      // after it, so that OnConnectionClose knows this last request was answered.
      MarkAnswered(conn);
      if (!upgrade) r.close_connection = true;
    }
    if (upgrade) return 0;  // civetweb runs the WebSocket handlers
    self->counters.count(r.status);
    http::Send(conn, r, head);
    self->counters.latency.observe(std::chrono::duration<double>(Clock::now() - t0).count());
    return r.status;
  }

  // civetweb's own rejections (unknown methods, request head too large, timeouts,
  // garbage): counted and answered here (http::RefusedBeforeRouting), and the
  // connection closes. Returning 0 tells civetweb the answer has gone out.
  static int OnHttpError(mg_connection* conn, int status, const char*) {
    Impl* self = FromConnection(conn);
    if (self != nullptr) ++self->counters.civetweb_errors;
    const mg_request_info* ri = mg_get_request_info(conn);
    const char* method = ri != nullptr ? ri->request_method : nullptr;
    MarkAnswered(conn);
    http::Send(conn, http::RefusedBeforeRouting(status, method), method != nullptr && std::strcmp(method, "HEAD") == 0);
    return 0;
  }

  // A request civetweb parsed and then dropped without routing it or calling
  // http_error (a target that is not a path: "OPTIONS *", an absolute URI for
  // another host) ends here with its connection, unanswered: it is answered now.
  // civetweb clears the method before reading each request, so a method still set
  // is the connection's last request; the mark tells one answered here apart (an
  // absolute URI for this server, or an http_error).
  static void OnConnectionClose(const mg_connection* conn) {
    Impl* self = FromConnection(conn);
    if (self == nullptr) return;
    self->feed.onConnectionClose(conn);
    const mg_request_info* ri = mg_get_request_info(conn);
    if (ri->request_method != nullptr && ri->request_uri != nullptr && !http::IsOriginForm(ri->request_uri) &&
        mg_get_user_connection_data(conn) == nullptr) {
      ++self->counters.civetweb_errors;
      http::Send(const_cast<mg_connection*>(conn), http::UnroutedTarget(ri->request_method),
                 std::strcmp(ri->request_method, "HEAD") == 0);
    }
    mg_set_user_connection_data(conn, nullptr);
  }
  static void MarkAnswered(const mg_connection* conn) {
    static char answered;
    mg_set_user_connection_data(conn, &answered);
  }

  static int OnWsConnect(const mg_connection* conn, void* cbdata) {
    return static_cast<Impl*>(cbdata)->feed.onConnect(conn);
  }
  static void OnWsReady(mg_connection* conn, void* cbdata) {
    Impl* self = static_cast<Impl*>(cbdata);
    self->feed.onReady(conn, self->sync);
    self->feed.readClient(conn, self->port);  // for the WebSocket's life
  }
  // Not reached with a client's frames (readClient reads them all); civetweb's
  // own reading starts only after readClient has ended the stream.
  static int OnWsData(mg_connection*, int, char*, size_t, void*) { return 0; }
  static void OnWsClose(const mg_connection* conn, void* cbdata) { static_cast<Impl*>(cbdata)->feed.onClose(conn); }

  const HttpServerOptions options;
  const MapSource& source;
  const Clock::time_point started;
  TileCache cache;
  http::RequestCounters counters;
  http::WebSocketFeed feed;
  http::MapSync sync;
  http::Router router;
  http::ChangePoller poller;
  int port = 0;
  std::unique_ptr<CivetServer> server;  // last: destroyed first
};

namespace {

std::vector<std::string> CivetOptions(const HttpServerOptions& o, const std::string& listen) {
  return {
      "listening_ports", listen,
      "num_threads", std::to_string(o.num_threads),
      "request_timeout_ms", std::to_string(o.request_timeout_ms),
      "enable_keep_alive", "yes",
      "keep_alive_timeout_ms", std::to_string(o.keep_alive_timeout_ms),
      "max_request_size", std::to_string(o.max_request_bytes),
      // The router wants the path as sent: no %-decoding, so %2e%2e and %2f stay text.
      "decode_url", "no",
      // The head and the body go out as two writes: without TCP_NODELAY, Nagle holds
      // the body until the client's delayed ACK, on every kept-alive request.
      "tcp_nodelay", "1",
      // WebSocket clients are read, and pinged, by http::WebSocketReader, not by
      // civetweb (which buffers a whole frame of any announced length).
  };
}

}  // namespace

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() = default;

Expected<std::unique_ptr<HttpServer>> HttpServer::Start(HttpServerOptions options, const MapSource& source) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>(std::move(options), source);
  const std::string listen = http::ListenSpec(impl->options.bind_address, impl->options.port);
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
    impl->server = std::make_unique<CivetServer>(CivetOptions(impl->options, listen), &callbacks, impl.get());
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
  mg_set_websocket_handler(const_cast<mg_context*>(impl->server->getContext()), "/ws", &Impl::OnWsConnect,
                           &Impl::OnWsReady, &Impl::OnWsData, &Impl::OnWsClose, impl.get());
  impl->sync.sync();
  Impl* raw = impl.get();
  impl->poller.start(std::chrono::milliseconds(impl->options.change_poll_interval_ms), [raw] { raw->sync.sync(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

int HttpServer::port() const { return impl_->port; }

HttpCounters HttpServer::counters() const {
  const Impl& i = *impl_;
  HttpCounters c = i.counters.snapshot();
  c.websocket_clients = static_cast<uint64_t>(std::max(i.feed.admitted(), 0));
  c.websocket_messages = i.feed.messages();
  c.websocket_dropped = i.feed.dropped();
  c.websocket_refused = i.feed.refused();
  return c;
}

TileCacheStats HttpServer::tileCacheStats() const { return impl_->cache.stats(); }

}  // namespace tessera
