#include "gateway/http/WebSocketSession.h"

#include <boost/asio/post.hpp>

#include "gateway/http/WebSocketFeed.h"

namespace tessera::http {

namespace beast = boost::beast;
namespace websocket = beast::websocket;

WebSocketSession::WebSocketSession(beast::tcp_stream stream, ConnectionTicket ticket, const SessionContext& ctx)
    : ws_(std::move(stream)), ticket_(std::move(ticket)), ctx_(ctx) {}

WebSocketSession::~WebSocketSession() { end(); }

void WebSocketSession::start(beast::http::request<beast::http::empty_body> upgrade) {
  upgrade_ = std::move(upgrade);
  // The WebSocket stream keeps its own timers: the TCP stream's would cut a quiet
  // but healthy client.
  beast::get_lowest_layer(ws_).expires_never();
  websocket::stream_base::timeout t;
  t.handshake_timeout = std::chrono::milliseconds(ctx_.options.request_timeout_ms);
  t.idle_timeout = 2 * ctx_.feed.pingInterval();  // a ping after half of it
  t.keep_alive_pings = true;
  ws_.set_option(t);
  ws_.read_message_max(WebSocketFeed::kMaxClientMessageBytes);
  ws_.auto_fragment(false);
  ws_.async_accept(upgrade_, [self = shared_from_this()](beast::error_code ec) { self->onAccept(ec); });
}

void WebSocketSession::onAccept(beast::error_code ec) {
  if (ec) {  // Beast has answered a malformed handshake (400) or the client went
    ctx_.feed.release();
    return;
  }
  std::weak_ptr<WebSocketSession> weak = weak_from_this();
  WebSocketFeed::Connection conn;
  // Weak: after stopAll the feed may outlive the session's registration.
  conn.write = [weak](const std::string& msg) {
    const std::shared_ptr<WebSocketSession> self = weak.lock();
    return self != nullptr && self->write(msg);
  };
  conn.close = [weak] {
    if (auto self = weak.lock()) {
      boost::asio::post(self->ws_.get_executor(), [self] {
        self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) {});
      });
    }
  };
  conn.abort = [weak] {
    if (const std::shared_ptr<WebSocketSession> self = weak.lock()) {
      {
        std::lock_guard lock(self->mu_);
        self->ended_ = true;
      }
      self->cv_.notify_all();
    }
  };
  id_ = ctx_.feed.attach(std::move(conn), ctx_.sync);
  if (id_ == 0) return;  // could not register: the connection closes
  readNext();
}

void WebSocketSession::readNext() {
  buffer_.clear();
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->onRead(ec); });
}

void WebSocketSession::onRead(beast::error_code ec) {
  if (!ec) {
    readNext();  // what the client sends is ignored
    return;
  }
  // Beast has sent the close frame (1009 or 1002) before failing the read.
  if (ec == websocket::error::message_too_big || ec == websocket::condition::protocol_violation)
    ctx_.feed.countRefused();
  end();
}

void WebSocketSession::end() {
  {
    std::lock_guard lock(mu_);
    ended_ = true;
  }
  cv_.notify_all();  // a write waiting on this connection returns
  if (id_ != 0) ctx_.feed.detach(std::exchange(id_, 0));
}

bool WebSocketSession::write(const std::string& msg) {
  auto w = std::make_shared<PendingWrite>();
  w->msg = msg;
  {
    std::lock_guard lock(mu_);
    if (ended_) return false;
  }
  std::shared_ptr<WebSocketSession> self = shared_from_this();  // the caller holds one
  boost::asio::post(ws_.get_executor(), [self, w] {
    self->ws_.text(true);
    self->ws_.async_write(boost::asio::buffer(w->msg),
                          [self, w](beast::error_code ec, std::size_t) { self->complete(w, !ec); });
  });
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, ctx_.feed.writeTimeout(), [&] { return w->done || ended_; });
  if (w->done) return w->ok;
  if (!ended_) {  // timed out: a client that does not read is cut
    lock.unlock();
    boost::asio::post(ws_.get_executor(), [self] { beast::get_lowest_layer(self->ws_).close(); });
  }
  return false;
}

void WebSocketSession::complete(const std::shared_ptr<PendingWrite>& w, bool ok) {
  {
    std::lock_guard lock(mu_);
    w->done = true;
    w->ok = ok;
  }
  cv_.notify_all();
}

}  // namespace tessera::http
