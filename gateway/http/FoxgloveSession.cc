#include "gateway/http/FoxgloveSession.h"

#include <array>
#include <string>
#include <string_view>
#include <utility>

#include <boost/asio/post.hpp>

#include "gateway/foxglove/FoxgloveProtocol.h"

namespace tessera::http {

namespace beast = boost::beast;
namespace websocket = beast::websocket;

FoxgloveSession::FoxgloveSession(beast::tcp_stream stream, ConnectionTicket ticket, const SessionContext& ctx)
    : ws_(std::move(stream)), ticket_(std::move(ticket)), ctx_(ctx) {}

FoxgloveSession::~FoxgloveSession() { end(); }

void FoxgloveSession::start(beast::http::request<beast::http::empty_body> upgrade) {
  upgrade_ = std::move(upgrade);
  beast::get_lowest_layer(ws_).expires_never();
  websocket::stream_base::timeout t;
  t.handshake_timeout = std::chrono::milliseconds(ctx_.options.request_timeout_ms);
  t.idle_timeout = 2 * ctx_.foxglove.pingInterval();
  t.keep_alive_pings = true;
  ws_.set_option(t);
  ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
    res.set(beast::http::field::sec_websocket_protocol,
            std::string(foxglove::kSubprotocol.data(), foxglove::kSubprotocol.size()));
  }));
  ws_.read_message_max(FoxgloveFeed::kMaxClientMessageBytes);
  ws_.auto_fragment(false);
  ws_.async_accept(upgrade_, [self = shared_from_this()](beast::error_code ec) { self->onAccept(ec); });
}

void FoxgloveSession::onAccept(beast::error_code ec) {
  if (ec) {
    ctx_.foxglove.release();
    return;
  }
  std::weak_ptr<FoxgloveSession> weak = weak_from_this();
  FoxgloveFeed::Connection conn;
  conn.write = [weak](const FoxgloveFeed::Frame& f) {
    const std::shared_ptr<FoxgloveSession> self = weak.lock();
    return self != nullptr && self->write(f);
  };
  conn.close = [weak] {
    if (auto self = weak.lock()) {
      boost::asio::post(self->ws_.get_executor(), [self] {
        self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) {});
      });
    }
  };
  conn.abort = [weak] {
    if (const std::shared_ptr<FoxgloveSession> self = weak.lock()) {
      {
        std::lock_guard lock(self->mu_);
        self->ended_ = true;
      }
      self->cv_.notify_all();
    }
  };
  id_ = ctx_.foxglove.attach(std::move(conn));
  if (id_ == 0) return;
  readNext();
}

void FoxgloveSession::readNext() {
  buffer_.clear();
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->onRead(ec); });
}

void FoxgloveSession::onRead(beast::error_code ec) {
  if (!ec) {
    if (ws_.got_text()) {
      const auto data = buffer_.cdata();
      ctx_.foxglove.onText(id_, std::string_view(static_cast<const char*>(data.data()), data.size()));
    } else {
      ctx_.foxglove.onBinary(id_);
    }
    readNext();
    return;
  }
  if (ec == websocket::error::message_too_big || ec == websocket::condition::protocol_violation)
    ctx_.foxglove.countRefused();
  end();
}

void FoxgloveSession::end() {
  {
    std::lock_guard lock(mu_);
    ended_ = true;
  }
  cv_.notify_all();
  if (id_ != 0) ctx_.foxglove.detach(std::exchange(id_, 0));
}

bool FoxgloveSession::write(const FoxgloveFeed::Frame& frame) {
  auto w = std::make_shared<PendingWrite>();
  w->frame = frame;
  {
    std::lock_guard lock(mu_);
    if (ended_) return false;
  }
  std::shared_ptr<FoxgloveSession> self = shared_from_this();
  boost::asio::post(ws_.get_executor(), [self, w] {
    self->ws_.binary(w->frame.binary);
    const std::array<boost::asio::const_buffer, 2> bufs{
        boost::asio::buffer(w->frame.head),
        w->frame.body ? boost::asio::buffer(*w->frame.body) : boost::asio::const_buffer{}};
    self->ws_.async_write(bufs, [self, w](beast::error_code ec, std::size_t) { self->complete(w, !ec); });
  });
  // A map takes longer to send than a status: a second more per MiB, as HTTP answers.
  const size_t bytes = frame.head.size() + (frame.body ? frame.body->size() : 0);
  const auto timeout = ctx_.foxglove.writeTimeout() + std::chrono::seconds(bytes >> 20);
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return w->done || ended_; });
  if (w->done) return w->ok;
  if (!ended_) {
    lock.unlock();
    boost::asio::post(ws_.get_executor(), [self] { beast::get_lowest_layer(self->ws_).close(); });
  }
  return false;
}

void FoxgloveSession::complete(const std::shared_ptr<PendingWrite>& w, bool ok) {
  {
    std::lock_guard lock(mu_);
    w->done = true;
    w->ok = ok;
  }
  cv_.notify_all();
}

}  // namespace tessera::http
