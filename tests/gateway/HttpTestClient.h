#pragma once
// A raw-socket HTTP/1.1 client for the gateway's tests: the request goes out byte
// for byte as written (malformed ones included), the answer is read until the server
// closes. Shared by the HTTP server's tests (tests/gateway/HttpServerTest.cc and
// tests/gateway/http/) and the HTTP row of the bad-input matrix
// (tests/reliability/BadInputHttpTest.cc).
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>

namespace tessera::http_test {

struct Reply {
  int status = 0;  // 0: no parsable status line (e.g. the server closed without answering)
  std::string head;
  std::string body;
  std::string header(const std::string& name) const {
    const std::string key = "\r\n" + name + ": ";
    const size_t at = head.find(key);
    if (at == std::string::npos) return "";
    const size_t from = at + key.size();
    return head.substr(from, head.find("\r\n", from) - from);
  }
};

inline int Connect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  timeval tv{5, 0};  // a broken server fails the test instead of hanging it
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Sends raw bytes, reads until the server closes, splits status / head / body.
inline Reply Exchange(int port, const std::string& request) {
  Reply r;
  const int fd = Connect(port);
  if (fd < 0) return r;
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);  // "that is all": the server answers a cut-short request now
  std::string all;
  char buf[8192];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) all.append(buf, static_cast<size_t>(n));
  ::close(fd);
  const size_t end = all.find("\r\n\r\n");
  r.head = all.substr(0, end);
  r.body = end == std::string::npos ? "" : all.substr(end + 4);
  if (all.rfind("HTTP/1.", 0) == 0 && all.size() >= 12) r.status = std::atoi(all.c_str() + 9);
  return r;
}

// What came back on a connection the client kept open: every byte until the server
// closed it or `wait` passed, and which of the two happened.
struct Conversation {
  std::string bytes;
  bool closed_by_server = false;
  std::chrono::milliseconds took{0};
  // How many responses the bytes hold: status lines, wherever they are (a body need
  // not end in a newline), so the bodies must not name "HTTP/1." themselves.
  int responses() const {
    int n = 0;
    for (size_t at = bytes.find("HTTP/1."); at != std::string::npos; at = bytes.find("HTTP/1.", at + 1)) ++n;
    return n;
  }
  int status() const { return bytes.rfind("HTTP/1.", 0) == 0 && bytes.size() >= 12 ? std::atoi(bytes.c_str() + 9) : 0; }
};

// Sends raw bytes and, unlike Exchange, keeps its side open (a kept-alive client):
// reads until the server closes or `wait` passes.
inline Conversation Converse(int port, const std::string& request,
                             std::chrono::milliseconds wait = std::chrono::milliseconds(3000)) {
  Conversation c;
  const int fd = Connect(port);
  if (fd < 0) return c;
  const auto t0 = std::chrono::steady_clock::now();
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  const auto deadline = t0 + wait;
  char buf[8192];
  while (std::chrono::steady_clock::now() < deadline) {
    timeval tv{0, 100 * 1000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n > 0) {
      c.bytes.append(buf, static_cast<size_t>(n));
    } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      c.closed_by_server = true;  // an orderly close or a reset
      break;
    }
  }
  c.took = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0);
  ::close(fd);
  return c;
}

inline Reply Request(int port, const std::string& method, const std::string& path, const std::string& body = "",
                     const std::string& extra_headers = "") {
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + extra_headers;
  if (!body.empty()) req += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  return Exchange(port, req + "\r\n" + body);
}

inline Reply Get(int port, const std::string& path) { return Request(port, "GET", path); }

inline bool IsPng(const std::string& body) {
  return body.size() > 8 && body.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

}  // namespace tessera::http_test
