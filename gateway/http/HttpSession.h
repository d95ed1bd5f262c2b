#pragma once
// One HTTP connection of the gateway's server (Boost.Beast on Asio, on the
// connection's strand): reads request heads one after another, answers each through
// the Router, and hands an admitted /ws upgrade to a WebSocketSession (/foxglove to
// a FoxgloveSession). No thread
// waits on a client: a connection costs its socket, its buffer (at most
// max_request_bytes) and a timer, whatever it sends or does not send.
//
// Limits, each closing the connection:
//   - the head of a request (request line and headers) must arrive within
//     request_timeout_ms of its first byte (of the connection, for the first
//     request) and within max_request_bytes (431 beyond);
//   - a kept-alive connection may stay silent keep_alive_timeout_ms between
//     requests;
//   - an answer must be taken within request_timeout_ms, plus a second for every
//     MiB of its body;
//   - heads that do not parse, versions other than HTTP/1.0 and 1.1, methods and
//     targets the router does not take: gateway/http/EarlyRefusal.h.
// A body is never read (GET and HEAD take none: the router refuses one); after an
// answer that closes, what the client still sends is read and dropped for a moment
// (at most 1 MiB), so the answer is not lost to a reset.
#include <array>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "gateway/http/Response.h"
#include "gateway/http/SessionContext.h"

namespace tessera::http {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(boost::asio::ip::tcp::socket socket, ConnectionTicket ticket, const SessionContext& ctx);
  void start();

 private:
  enum class Wait { kFirstRequest, kKeptAlive };
  void readHead(Wait wait);
  void onHead(boost::beast::error_code ec);
  void refuse(Response r);
  void answer(Response r, bool head_only);
  void lingerThenClose();
  void drain();

  boost::beast::tcp_stream stream_;
  boost::beast::flat_buffer buffer_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::empty_body>> parser_;
  ConnectionTicket ticket_;
  const SessionContext& ctx_;
  std::string head_;  // the answer being written
  Response response_;
  std::size_t drained_ = 0;
  std::array<char, 4096> scratch_{};
};

}  // namespace tessera::http
