#pragma once
// One /ws client of the gateway's HTTP server, after its upgrade was admitted
// (Boost.Beast's WebSocket stream, on the connection's strand). The feed's messages
// go out through it (WebSocketFeed::Connection); what the client sends is read and
// ignored, within RFC 6455 as Beast enforces it:
//   - a message over WebSocketFeed::kMaxClientMessageBytes is refused at its frame
//     head, before its payload is read (close 1009), so memory per client stays
//     bounded whatever the client announces;
//   - an unmasked frame, reserved bits set (no extension is negotiated), an opcode
//     RFC 6455 does not define, a control frame fragmented or over 125 bytes, a
//     continuation outside a message (close 1002);
//   - a ping is answered with a pong carrying its payload, a close with a close.
// Both refusals count in websocket_refused. A client silent for a ping interval is
// pinged; silent for two (a frame cut short included), it is cut.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "gateway/http/SessionContext.h"

namespace tessera::http {

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  // `stream` has had its upgrade request read; the feed has admitted it (admit()).
  WebSocketSession(boost::beast::tcp_stream stream, ConnectionTicket ticket, const SessionContext& ctx);
  ~WebSocketSession();  // detaches from the feed if the connection had not ended
  // Answers the upgrade, then serves the client until the connection ends.
  void start(boost::beast::http::request<boost::beast::http::empty_body> upgrade);

 private:
  struct PendingWrite {
    std::string msg;
    bool done = false, ok = false;
  };
  void onAccept(boost::beast::error_code ec);
  void readNext();
  void onRead(boost::beast::error_code ec);
  void end();  // idempotent
  // WebSocketFeed::Connection, called on the client's sender thread.
  bool write(const std::string& msg);
  void complete(const std::shared_ptr<PendingWrite>& w, bool ok);

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::beast::flat_buffer buffer_;
  boost::beast::http::request<boost::beast::http::empty_body> upgrade_;
  ConnectionTicket ticket_;
  const SessionContext& ctx_;
  uint64_t id_ = 0;  // the feed's, once attached
  std::mutex mu_;    // guards ended_ (set by end) and the pending write's state
  std::condition_variable cv_;
  bool ended_ = false;
};

}  // namespace tessera::http
