#pragma once
// One /foxglove client of the gateway's HTTP server (Boost.Beast's WebSocket
// stream, on the connection's strand), after its upgrade was admitted: answers the
// handshake with Sec-WebSocket-Protocol: foxglove.websocket.v1 (the router has
// refused upgrades that do not offer it), sends what gateway/http/FoxgloveFeed.h
// gives it, and hands what the client sends to the feed. The limits are /ws's
// (gateway/http/WebSocketSession.h): a message over
// FoxgloveFeed::kMaxClientMessageBytes is refused at its frame head (close 1009),
// a frame against RFC 6455 closes with 1002, both counted in the feed's refused();
// a client silent for a ping interval is pinged, for two it is cut.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "gateway/http/FoxgloveFeed.h"
#include "gateway/http/SessionContext.h"

namespace tessera::http {

class FoxgloveSession : public std::enable_shared_from_this<FoxgloveSession> {
 public:
  // `stream` has had its upgrade request read; the feed has admitted it.
  FoxgloveSession(boost::beast::tcp_stream stream, ConnectionTicket ticket, const SessionContext& ctx);
  ~FoxgloveSession();
  void start(boost::beast::http::request<boost::beast::http::empty_body> upgrade);

 private:
  struct PendingWrite {
    FoxgloveFeed::Frame frame;
    bool done = false, ok = false;
  };
  void onAccept(boost::beast::error_code ec);
  void readNext();
  void onRead(boost::beast::error_code ec);
  void end();
  bool write(const FoxgloveFeed::Frame& frame);  // on the client's sender thread
  void complete(const std::shared_ptr<PendingWrite>& w, bool ok);

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::beast::flat_buffer buffer_;
  boost::beast::http::request<boost::beast::http::empty_body> upgrade_;
  ConnectionTicket ticket_;
  const SessionContext& ctx_;
  uint64_t id_ = 0;
  std::mutex mu_;  // guards ended_ and the pending write's state
  std::condition_variable cv_;
  bool ended_ = false;
};

}  // namespace tessera::http
