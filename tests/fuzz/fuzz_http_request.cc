// libFuzzer target for the gateway's HTTP side (gateway/HttpServer.h): each input
// is sent as raw bytes, on a fresh loopback connection, to one HttpServer started
// once over a small WorldGridMapSource (Beast's parser, the router, tiles,
// exports, the WebSocket upgrade and the token check all see it). The half-close
// after the input makes the server answer at once.
//
// Fails (abort) when: the process crashes or a sanitizer fires (as usual), the
// server answers 500 (an internal error is a bug), or it stops accepting
// connections or answering a plain request afterwards.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <memory>
#include <string>

#include "gateway/HttpServer.h"
#include "gateway/WorldGridMapSource.h"

namespace {

tessera::WorldGridMapSource* g_source = nullptr;
std::unique_ptr<tessera::HttpServer> g_server;
int g_port = 0;
int g_last_errno = 0;  // of the last read: why a reply ended

int Connect() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  timeval tv{3, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(g_port));
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  int rc = ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  if (rc != 0 && errno == EINTR) {  // the connect goes on: wait for its outcome
    pollfd p{fd, POLLOUT, 0};
    int err = 0;
    socklen_t len = sizeof err;
    if (::poll(&p, 1, 3000) == 1 && ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) rc = 0;
  }
  if (rc != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Sends, half-closes, reads the answer (at most 1 MiB kept).
bool Exchange(const uint8_t* data, size_t size, std::string* reply) {
  const int fd = Connect();
  if (fd < 0) return false;
  size_t sent = 0;
  while (sent < size) {
    const ssize_t n = ::send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the server may cut a request it rejected
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  char buf[8192];
  ssize_t n = 0;
  // libFuzzer's timeout timer (SIGALRM every second) interrupts blocking calls.
  while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0 || (n < 0 && errno == EINTR)) {
    if (n > 0 && reply->size() < (1u << 20)) reply->append(buf, static_cast<size_t>(n));
  }
  g_last_errno = n < 0 ? errno : 0;
  ::close(fd);
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_source = new tessera::WorldGridMapSource(0.05);
  for (int i = 0; i < 600; i += 7) g_source->add(i, (i * 13) % 500, i % 2 ? 2.0f : -2.0f, 10.0f);
  tessera::HttpServerOptions o;
  o.port = 0;
  o.request_timeout_ms = 500;
  o.max_export_cells = 1 << 20;
  auto s = tessera::HttpServer::Start(o, *g_source);
  if (!s) std::abort();
  g_server = std::move(*s);
  g_port = g_server->port();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string reply;
  if (!Exchange(data, size, &reply)) std::abort();  // no longer accepting
  // Every answer on the connection (keep-alive may carry several): none is a 500.
  for (size_t at = reply.find("HTTP/1.1 500"); at != std::string::npos; at = reply.find("HTTP/1.1 500", at + 1)) {
    if (at == 0 || reply.compare(at - 2, 2, "\r\n") == 0) std::abort();
  }
  // Still serving.
  static const std::string kProbe = "GET /api/status HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  std::string probe;
  if (!Exchange(reinterpret_cast<const uint8_t*>(kProbe.data()), kProbe.size(), &probe) ||
      probe.rfind("HTTP/1.1 200", 0) != 0) {
    const tessera::HttpCounters c = g_server->counters();
    std::fprintf(stderr, "fuzz_http_request: the probe got '%.200s' (%s; requests %llu, websocket clients %llu)\n",
                 probe.c_str(), std::strerror(g_last_errno), static_cast<unsigned long long>(c.requests),
                 static_cast<unsigned long long>(c.websocket_clients));
    std::abort();
  }
  return 0;
}
