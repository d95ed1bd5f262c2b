#include "gateway/http/Listener.h"

#include <boost/asio/post.hpp>
#include <boost/asio/ip/v6_only.hpp>
#include <boost/asio/strand.hpp>

#include "gateway/http/HttpSession.h"
#include "gateway/http/RequestCounters.h"

namespace tessera::http {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

Listener::Listener(asio::io_context& ioc, tcp::acceptor acceptor)
    : ioc_(ioc), acceptor_(std::move(acceptor)), retry_(acceptor_.get_executor()) {}

Expected<std::shared_ptr<Listener>> Listener::Bind(asio::io_context& ioc, const std::string& address, int port) {
  const std::string where = (address.find(':') != std::string::npos ? "[" + address + "]" : address) + ":" +
                            std::to_string(port);
  boost::system::error_code ec;
  const asio::ip::address a = asio::ip::make_address(address, ec);
  if (ec) return MakeError(ErrorKind::kInvalidArgument, "cannot listen on " + where + ": " + ec.message());
  const tcp::endpoint endpoint(a, static_cast<unsigned short>(port));
  tcp::acceptor acceptor(asio::make_strand(ioc));
  const auto fail = [&](const char* step) {
    return MakeError(ErrorKind::kEnvironment, "cannot listen on " + where + ": " + step + ": " + ec.message());
  };
  if (acceptor.open(endpoint.protocol(), ec)) return fail("socket");
  if (acceptor.set_option(asio::socket_base::reuse_address(true), ec)) return fail("SO_REUSEADDR");
  if (a.is_v6() && acceptor.set_option(asio::ip::v6_only(true), ec)) return fail("IPV6_V6ONLY");
  if (acceptor.bind(endpoint, ec)) return fail("bind");
  if (acceptor.listen(asio::socket_base::max_listen_connections, ec)) return fail("listen");
  const int bound = acceptor.local_endpoint(ec).port();
  if (ec) return fail("getsockname");
  std::shared_ptr<Listener> l(new Listener(ioc, std::move(acceptor)));
  l->port_ = bound;
  return l;
}

void Listener::start(const SessionContext* ctx, int max_connections) {
  ctx_ = ctx;
  max_connections_ = max_connections;
  asio::post(acceptor_.get_executor(), [self = shared_from_this()] { self->acceptNext(); });
}

void Listener::stop() {
  asio::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ignored;
    self->retry_.cancel();
    self->acceptor_.close(ignored);
  });
}

void Listener::acceptNext() {
  if (!acceptor_.is_open()) return;
  // Each connection on a strand of its own: its handlers never run concurrently.
  acceptor_.async_accept(asio::make_strand(ioc_),
                         [self = shared_from_this()](boost::system::error_code ec, tcp::socket socket) {
                           self->onAccept(ec, std::move(socket));
                         });
}

void Listener::onAccept(boost::system::error_code ec, tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;  // stopped
  if (ec) {
    if (ec == asio::error::no_descriptors || ec == asio::error::no_buffer_space || ec == asio::error::no_memory ||
        ec.value() == ENFILE) {
      retry_.expires_after(std::chrono::milliseconds(50));
      retry_.async_wait([self = shared_from_this()](boost::system::error_code e) {
        if (!e) self->acceptNext();
      });
      return;
    }
    acceptNext();  // the connection failed before it was accepted (a reset): the next one
    return;
  }
  RequestCounters& counters = ctx_->counters;
  if (counters.connections_open.load() >= max_connections_) {
    ++counters.connections_refused;
    boost::system::error_code ignored;
    socket.close(ignored);
  } else {
    boost::system::error_code ignored;
    // The head and the body go out in one write; no delay waiting for an ACK either.
    socket.set_option(tcp::no_delay(true), ignored);
    std::make_shared<HttpSession>(std::move(socket), ConnectionTicket(&counters.connections_open), *ctx_)->start();
  }
  acceptNext();
}

}  // namespace tessera::http
