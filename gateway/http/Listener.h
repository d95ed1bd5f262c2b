#pragma once
// The gateway's listening socket: accepts connections on their own strands and
// starts an HttpSession for each, up to max_connections open at once. Beyond that a
// new connection is closed at once and counted (connections_refused), so the
// connections already open, and the file descriptors the rest of the process needs,
// are not starved. Out of descriptors (EMFILE, ENFILE) or buffers, accepting waits
// 50 ms and tries again instead of spinning.
#include <memory>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "core/Expected.h"
#include "gateway/http/SessionContext.h"

namespace tessera::http {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Binds (address reuse on, so a restarted gateway gets its port back) and listens;
  // kEnvironment naming the address and port when that fails.
  static Expected<std::shared_ptr<Listener>> Bind(boost::asio::io_context& ioc, const std::string& address, int port);

  int port() const { return port_; }
  // Accepts until stop(). `ctx` must outlive every session; `max_connections` > 0.
  void start(const SessionContext* ctx, int max_connections);
  // Closes the listening socket (on its strand); sessions already open go on.
  void stop();

 private:
  Listener(boost::asio::io_context& ioc, boost::asio::ip::tcp::acceptor acceptor);
  void acceptNext();
  void onAccept(boost::system::error_code ec, boost::asio::ip::tcp::socket socket);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_;
  const SessionContext* ctx_ = nullptr;
  int max_connections_ = 0;
  int port_ = 0;
};

}  // namespace tessera::http
