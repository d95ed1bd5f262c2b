#include "gateway/HttpServer.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>

#include "gateway/http/BearerAuth.h"
#include "gateway/http/ChangePoller.h"
#include "gateway/http/FoxgloveFeed.h"
#include "gateway/http/Listener.h"
#include "gateway/http/MapSync.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Router.h"
#include "gateway/http/SessionContext.h"
#include "gateway/http/WebSocketFeed.h"

namespace tessera {

namespace {

using Clock = std::chrono::steady_clock;

bool IsNumericAddress(const std::string& a) {
  unsigned char buf[sizeof(in6_addr)];
  return inet_pton(AF_INET, a.c_str(), buf) == 1 || inet_pton(AF_INET6, a.c_str(), buf) == 1;
}

// Descriptors kept free for the rest of the process (DDS, the map file, logs).
constexpr rlim_t kReservedDescriptors = 256;

// Raises the soft descriptor limit to fit `wanted` connections where the hard limit
// allows; the connections that fit beside the reserve (at least 16).
int FitConnections(int wanted) {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return wanted;
  const rlim_t need = static_cast<rlim_t>(wanted) + kReservedDescriptors;
  if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur < need) {
    rlimit raised = lim;
    raised.rlim_cur = lim.rlim_max == RLIM_INFINITY ? need : std::min(need, lim.rlim_max);
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
  }
  if (lim.rlim_cur == RLIM_INFINITY || lim.rlim_cur >= need) return wanted;
  const rlim_t room = lim.rlim_cur > kReservedDescriptors + 16 ? lim.rlim_cur - kReservedDescriptors : 16;
  return static_cast<int>(std::min<rlim_t>(room, static_cast<rlim_t>(wanted)));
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
  if (!IsNumericAddress(bind_address)) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "bind_address '" + bind_address + "' is not a numeric IPv4 or IPv6 address");
  }
  if (port < 0 || port > 65535) {
    return MakeError(ErrorKind::kInvalidArgument, "port " + std::to_string(port) + " outside [0, 65535]");
  }
  if (num_threads < 1 || num_threads > 256) {
    return MakeError(ErrorKind::kInvalidArgument, "num_threads " + std::to_string(num_threads) + " outside [1, 256]");
  }
  if (max_connections < 16 || max_connections > (1 << 20)) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_connections " + std::to_string(max_connections) + " outside [16, 1048576]");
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
  if (max_websocket_clients < 0 || max_websocket_clients > 1024) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_websocket_clients " + std::to_string(max_websocket_clients) + " outside [0, 1024]");
  }
  if (max_foxglove_clients < 0 || max_foxglove_clients > 1024) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_foxglove_clients " + std::to_string(max_foxglove_clients) + " outside [0, 1024]");
  }
  if (websocket_min_interval_ms < 1 || change_poll_interval_ms < 1 || websocket_max_tiles < 1) {
    return MakeError(ErrorKind::kInvalidArgument,
                     "websocket_min_interval_ms, change_poll_interval_ms and websocket_max_tiles must be positive");
  }
  if (max_export_cells < 1) return MakeError(ErrorKind::kInvalidArgument, "max_export_cells must be positive");
  if (Status s = tile_cache.validate(); !s) return s;
  return tiles.validate();
}

// The server's parts, in the order they are made; destroyed in reverse, so the
// I/O context (and every session it still holds) goes before what sessions use.
struct HttpServer::Impl {
  Impl(HttpServerOptions o, const MapSource& s)
      : options(std::move(o)),
        source(s),
        started(Clock::now()),
        cache(options.tile_cache),
        feed(options, source),
        foxglove(options, source),
        sync(source, cache, feed),
        router(options, source, cache, sync, counters, feed, foxglove, started),
        ioc(options.num_threads),
        work(boost::asio::make_work_guard(ioc)) {}
  ~Impl() { Stop(); }

  void Stop() noexcept {
    poller.stop();
    if (listener) listener->stop();
    // WebSocket clients are told (1001) and given a moment to go; then their
    // senders are stopped, then the threads.
    feed.closeAll();
    foxglove.closeAll();
    for (const auto end = Clock::now() + std::chrono::milliseconds(200);
         (feed.admitted() > 0 || foxglove.admitted() > 0) && Clock::now() < end;)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    feed.stopAll();
    foxglove.stopAll();
    ioc.stop();
    for (std::thread& t : threads)
      if (t.joinable()) t.join();
    threads.clear();
  }

  // A handler that throws (the router's exceptions are answered as 500 before they
  // get here) ends that handler's connection only; the thread goes on.
  void run() noexcept {
    for (;;) {
      try {
        ioc.run();
        return;
      } catch (...) {
      }
    }
  }

  const HttpServerOptions options;
  const MapSource& source;
  const Clock::time_point started;
  TileCache cache;
  http::RequestCounters counters;
  http::WebSocketFeed feed;
  http::FoxgloveFeed foxglove;
  http::MapSync sync;
  http::Router router;
  http::ChangePoller poller;
  std::unique_ptr<http::SessionContext> context;
  boost::asio::io_context ioc;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work;  // run() until stop()
  std::shared_ptr<http::Listener> listener;
  std::vector<std::thread> threads;
};

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() = default;

Expected<std::unique_ptr<HttpServer>> HttpServer::Start(HttpServerOptions options, const MapSource& source) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>(std::move(options), source);
  const HttpServerOptions& o = impl->options;
  auto listener = http::Listener::Bind(impl->ioc, o.bind_address, o.port);
  if (!listener.ok()) return listener.error();
  impl->listener = std::move(*listener);
  impl->context = std::make_unique<http::SessionContext>(
      http::SessionContext{o, impl->router, impl->feed, impl->foxglove, impl->sync, impl->counters,
                           impl->listener->port()});
  impl->sync.sync();
  impl->listener->start(impl->context.get(), FitConnections(o.max_connections));
  try {
    for (int i = 0; i < o.num_threads; ++i) impl->threads.emplace_back([raw = impl.get()] { raw->run(); });
  } catch (const std::system_error& e) {
    return MakeError(ErrorKind::kEnvironment, std::string("cannot start the HTTP server's threads: ") + e.what());
  }
  Impl* raw = impl.get();
  impl->poller.start(std::chrono::milliseconds(o.change_poll_interval_ms), [raw] { raw->sync.sync(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

int HttpServer::port() const { return impl_->listener->port(); }

HttpCounters HttpServer::counters() const {
  const Impl& i = *impl_;
  HttpCounters c = i.counters.snapshot();
  c.websocket_clients = static_cast<uint64_t>(std::max(i.feed.admitted(), 0));
  c.websocket_messages = i.feed.messages();
  c.websocket_dropped = i.feed.dropped();
  c.websocket_refused = i.feed.refused();
  c.foxglove_clients = static_cast<uint64_t>(std::max(i.foxglove.admitted(), 0));
  c.foxglove_messages = i.foxglove.messages();
  c.foxglove_dropped = i.foxglove.dropped();
  c.foxglove_refused = i.foxglove.refused();
  c.foxglove_bad_messages = i.foxglove.badMessages();
  return c;
}

TileCacheStats HttpServer::tileCacheStats() const { return impl_->cache.stats(); }

}  // namespace tessera
