#include "gateway/http/HttpSession.h"

#include <chrono>
#include <exception>
#include <string_view>
#include <utility>

#include <boost/asio/write.hpp>

#include "gateway/http/EarlyRefusal.h"
#include "gateway/http/FoxgloveFeed.h"
#include "gateway/http/FoxgloveSession.h"
#include "gateway/http/Request.h"
#include "gateway/http/RequestCounters.h"
#include "gateway/http/Router.h"
#include "gateway/http/WebSocketFeed.h"
#include "gateway/http/WebSocketSession.h"

namespace tessera::http {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
using Clock = std::chrono::steady_clock;

namespace {

std::string_view View(beast::string_view s) { return {s.data(), s.size()}; }

constexpr std::size_t kMaxDrainBytes = std::size_t{1} << 20;
constexpr std::size_t kFirstReadBytes = 4096;

}  // namespace

HttpSession::HttpSession(asio::ip::tcp::socket socket, ConnectionTicket ticket, const SessionContext& ctx)
    : stream_(std::move(socket)),
      // The parser stops at max_request_bytes; the buffer may hold one read more.
      buffer_(static_cast<std::size_t>(ctx.options.max_request_bytes) + kFirstReadBytes),
      ticket_(std::move(ticket)),
      ctx_(ctx) {}

void HttpSession::start() { readHead(Wait::kFirstRequest); }

void HttpSession::readHead(Wait wait) {
  parser_.emplace();
  parser_->header_limit(static_cast<std::uint32_t>(ctx_.options.max_request_bytes));
  const auto request_timeout = std::chrono::milliseconds(ctx_.options.request_timeout_ms);
  auto on_head = [self = shared_from_this()](beast::error_code ec, std::size_t) { self->onHead(ec); };
  if (wait == Wait::kKeptAlive && buffer_.size() == 0) {
    // Between requests a connection may stay silent keep_alive_timeout_ms; the
    // next head's time starts with its first byte.
    stream_.expires_after(std::chrono::milliseconds(ctx_.options.keep_alive_timeout_ms));
    stream_.async_read_some(buffer_.prepare(kFirstReadBytes),
                            [self = shared_from_this(), request_timeout, on_head](beast::error_code ec, std::size_t n) {
                              if (ec) return;  // silent or gone between requests: the connection ends
                              self->buffer_.commit(n);
                              self->stream_.expires_after(request_timeout);
                              bhttp::async_read_header(self->stream_, self->buffer_, *self->parser_, on_head);
                            });
    return;
  }
  stream_.expires_after(request_timeout);
  bhttp::async_read_header(stream_, buffer_, *parser_, on_head);
}

void HttpSession::onHead(beast::error_code ec) {
  RequestCounters& counters = ctx_.counters;
  if (ec) {
    // Hung up, or silent to the timeout, before a byte: nothing to answer or count.
    if (buffer_.size() == 0 && !parser_->got_some()) return;
    const bool parse_error = ec.category() == bhttp::make_error_code(bhttp::error::bad_method).category();
    if (!parse_error) {  // timed out mid-head (the timer has closed the socket), or a socket error
      ++counters.rejected_before_routing;
      return;
    }
    ++counters.rejected_before_routing;
    if (ec == bhttp::error::header_limit || ec == bhttp::error::buffer_overflow) {
      refuse(RefusedBeforeRouting(431, "request head larger than " + std::to_string(ctx_.options.max_request_bytes) +
                                           " bytes"));
    } else if (ec == bhttp::error::bad_version) {
      refuse(RefusedBeforeRouting(505, "HTTP version not supported: HTTP/1.0 and HTTP/1.1 only"));
    } else if (ec == bhttp::error::end_of_stream || ec == bhttp::error::partial_message) {
      refuse(RefusedBeforeRouting(400, "bad request: the request head was cut short"));
    } else {
      refuse(RefusedBeforeRouting(400, "bad request: malformed request line or header (" + ec.message() + ")"));
    }
    return;
  }
  const auto t0 = Clock::now();
  const auto& req = parser_->get();
  const std::string_view method = View(req.method_string());
  const bool head_only = method == "HEAD";
  if (req.version() != 10 && req.version() != 11) {
    ++counters.rejected_before_routing;
    Response r = RefusedBeforeRouting(505, "HTTP version not supported: HTTP/1.0 and HTTP/1.1 only");
    answer(std::move(r), head_only);
    return;
  }
  if (!IsRoutedMethod(method)) {
    ++counters.rejected_before_routing;
    answer(MethodNotRouted(), false);
    return;
  }
  const std::optional<RoutedTarget> target = SplitTarget(View(req.target()), ctx_.options.bind_address, ctx_.port);
  if (!target) {
    ++counters.rejected_before_routing;
    answer(UnroutedTarget(method), head_only);
    return;
  }
  Request rq;
  rq.method = method;
  rq.path = target->path;
  rq.query = target->query;
  std::string protocols;  // Sec-WebSocket-Protocol headers, joined as RFC 9110 joins a list
  for (const auto& f : req) {
    ++rq.header_lines;
    switch (f.name()) {
      case bhttp::field::sec_websocket_protocol:
        if (!protocols.empty()) protocols += ", ";
        protocols.append(f.value().data(), f.value().size());
        break;
      case bhttp::field::if_none_match: rq.if_none_match = View(f.value()); break;
      case bhttp::field::authorization: rq.authorization = View(f.value()); break;
      case bhttp::field::upgrade: rq.upgrade = View(f.value()); break;
      case bhttp::field::content_length:
        if (rq.content_length_headers++ == 0) rq.content_length = View(f.value());
        break;
      case bhttp::field::transfer_encoding: rq.transfer_encoding = true; break;
      default: break;
    }
  }
  rq.websocket_protocol = protocols;
  Response r;
  Upgrade upgrade = Upgrade::kNone;
  try {
    r = ctx_.router.handle(rq, &upgrade);
  } catch (const std::exception& e) {
    r = InternalError(std::string("internal error: ") + e.what());
  } catch (...) {
    r = InternalError("internal error");
  }
  if (upgrade == Upgrade::kChangeFeed) {
    if (ctx_.feed.admit()) {
      auto ws = std::make_shared<WebSocketSession>(std::move(stream_), std::move(ticket_), ctx_);
      ws->start(parser_->release());
      return;
    }
    r = TextResponse(503, "too many WebSocket clients (" + std::to_string(ctx_.options.max_websocket_clients) + ")");
  } else if (upgrade == Upgrade::kFoxglove) {
    if (ctx_.foxglove.admit()) {
      auto ws = std::make_shared<FoxgloveSession>(std::move(stream_), std::move(ticket_), ctx_);
      ws->start(parser_->release());
      return;
    }
    r = TextResponse(503, "too many Foxglove clients (" + std::to_string(ctx_.options.max_foxglove_clients) + ")");
  }
  // An absolute URI closes after its answer: the server does not proxy, and a client
  // that sends one is not a browser keeping a connection.
  // A body is never read (405s for other methods answer without it): what follows
  // on the connection cannot be framed, so it closes.
  if (target->absolute || !req.keep_alive() || !parser_->is_done() || ctx_.options.keep_alive_timeout_ms == 0)
    r.close_connection = true;
  counters.count(r.status);
  counters.latency.observe(std::chrono::duration<double>(Clock::now() - t0).count());
  answer(std::move(r), head_only);
}

void HttpSession::refuse(Response r) { answer(std::move(r), false); }

void HttpSession::answer(Response r, bool head_only) {
  response_ = std::move(r);
  head_ = SerializeHead(response_);
  const bool with_body = !head_only && !response_.no_body && !response_.body.empty();
  const std::array<asio::const_buffer, 2> bufs{asio::buffer(head_),
                                               with_body ? asio::buffer(response_.body) : asio::const_buffer{}};
  // A client must take the answer within request_timeout_ms, plus a second per MiB.
  stream_.expires_after(std::chrono::milliseconds(ctx_.options.request_timeout_ms) +
                        std::chrono::seconds(response_.body.size() >> 20));
  asio::async_write(stream_, bufs, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) return;  // the client is gone or too slow: the connection ends
    if (self->response_.close_connection) {
      self->lingerThenClose();
    } else {
      self->readHead(Wait::kKeptAlive);
    }
  });
}

void HttpSession::lingerThenClose() {
  beast::error_code ignored;
  stream_.socket().shutdown(asio::ip::tcp::socket::shutdown_send, ignored);
  stream_.expires_after(std::chrono::seconds(1));
  drain();
}

void HttpSession::drain() {
  stream_.async_read_some(asio::buffer(scratch_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->drained_ += n;
    if (ec || self->drained_ > kMaxDrainBytes) return;  // the session, and its socket, end
    self->drain();
  });
}

}  // namespace tessera::http
