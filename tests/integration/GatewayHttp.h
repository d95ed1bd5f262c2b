#pragma once
// A test's view of a running gateway: the port a `tessera gateway --port 0` listens
// on, and a minimal HTTP/1.0 GET over loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "support/TestProcess.h"

namespace tessera {

struct HttpReply {
  int status = 0;
  std::string body;
};

inline HttpReply HttpGet(int port, const std::string& path) {
  HttpReply r;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return r;
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string all;
  char buf[65536];
  ssize_t n;
  while ((n = read(fd, buf, sizeof buf)) > 0) all.append(buf, static_cast<size_t>(n));
  close(fd);
  const size_t sp = all.find(' '), hdr_end = all.find("\r\n\r\n");
  if (sp == std::string::npos || hdr_end == std::string::npos) return r;
  r.status = std::atoi(all.c_str() + sp + 1);
  r.body = all.substr(hdr_end + 4);
  return r;
}

// The port of a `tessera gateway --port 0`: it prints its URL
// (http://127.0.0.1:PORT/) as the first line of stdout once it listens. 0 when that
// does not happen within timeout_s (or the gateway exits first).
inline int GatewayPort(TestProcess& gateway, double timeout_s = 30.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  const std::string prefix = "http://127.0.0.1:";
  for (;;) {
    const std::string o = gateway.out();
    const size_t eol = o.find('\n');
    if (o.rfind(prefix, 0) == 0 && eol != std::string::npos) return std::atoi(o.c_str() + prefix.size());
    if (!gateway.running() || std::chrono::steady_clock::now() >= end) return 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

}  // namespace tessera
