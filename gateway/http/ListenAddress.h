#pragma once
// The numeric bind address as civetweb and the sockets API take it.
#include <string>

namespace tessera::http {

// Whether `a` is a numeric IPv4 or IPv6 address; *is_v6 says which.
bool IsNumericAddress(const std::string& a, bool* is_v6);
// civetweb's listening_ports syntax: "addr:port", IPv6 in brackets.
std::string ListenSpec(const std::string& bind_address, int port);
// Opens and closes one connection to the listener on (bind_address, port) (the
// wildcard addresses mean loopback): wakes a poll on the listening socket.
void PokeListener(const std::string& bind_address, int port) noexcept;

}  // namespace tessera::http
