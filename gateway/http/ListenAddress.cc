#include "gateway/http/ListenAddress.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>

namespace tessera::http {

bool IsNumericAddress(const std::string& a, bool* is_v6) {
  unsigned char buf[sizeof(struct in6_addr)];
  if (inet_pton(AF_INET, a.c_str(), buf) == 1) {
    *is_v6 = false;
    return true;
  }
  if (inet_pton(AF_INET6, a.c_str(), buf) == 1) {
    *is_v6 = true;
    return true;
  }
  return false;
}

std::string ListenSpec(const std::string& bind_address, int port) {
  bool v6 = false;
  IsNumericAddress(bind_address, &v6);
  return (v6 ? "[" + bind_address + "]" : bind_address) + ":" + std::to_string(port);
}

void PokeListener(const std::string& bind_address, int port) noexcept {
  bool v6 = false;
  IsNumericAddress(bind_address, &v6);
  const int fd = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  if (v6) {
    sockaddr_in6 a{};
    a.sin6_family = AF_INET6;
    a.sin6_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET6, bind_address.c_str(), &a.sin6_addr);
    if (IN6_IS_ADDR_UNSPECIFIED(&a.sin6_addr)) a.sin6_addr = in6addr_loopback;
    (void)::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  } else {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, bind_address.c_str(), &a.sin_addr);
    if (a.sin_addr.s_addr == htonl(INADDR_ANY)) a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    (void)::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  }
  ::close(fd);
}

}  // namespace tessera::http
