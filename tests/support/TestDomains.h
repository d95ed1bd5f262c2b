#pragma once
// DDS domains whose discovery port no other program can hold by chance.
//
// A participant of domain d listens for discovery on the shared multicast port
// 7400 + 250 d (RTPS's PB + DG d), bound with SO_REUSEADDR so that every participant
// of the host can share it. A UDP socket bound to that port WITHOUT SO_REUSEADDR
// makes every later bind fail, and Fast DDS 2.9 then runs the participant without
// its discovery listener, silently: nothing on that domain ever matches (no error,
// no warning). Such sockets are common: every Fast DDS participant holds two output
// sockets bound to kernel-chosen (ephemeral) ports without SO_REUSEADDR, so a test
// process of one domain can, by chance, sit on the discovery port of the domain the
// next test claims. With Linux's default ephemeral range 32768-60999, domains 102 to
// 214 are exposed. The unicast ports (7410 + 250 d + 2 p and the next one) are not:
// Fast DDS moves to the next participant id when one is taken.
#include <fstream>

namespace tessera {

struct PortRange {
  int first = 0, last = 0;  // inclusive
  bool contains(int port) const { return port >= first && port <= last; }
};

// The kernel's ephemeral port range (net.ipv4.ip_local_port_range); Linux's default
// when it cannot be read.
inline PortRange EphemeralPortRange() {
  PortRange r{32768, 60999};
  std::ifstream in("/proc/sys/net/ipv4/ip_local_port_range");
  int a = 0, b = 0;
  if (in >> a >> b && a > 0 && b >= a) r = {a, b};
  return r;
}

// The RTPS discovery multicast port of a domain (the one port that must be shared).
inline int SpdpMulticastPort(int domain) { return 7400 + 250 * domain; }

struct DomainRange {
  int first = 1, count = 0;  // [first, first + count)
};

// Test domains: 1 up to the last one whose discovery port lies below the ephemeral
// range (1..101 by default), at most 199 (TestIds.h: 200..232 are the viewer
// test's). When the range starts so low that none is safe, all of 1..199, as before.
inline DomainRange SafeTestDomains(const PortRange& ephemeral = EphemeralPortRange()) {
  int count = 0;
  while (count < 199 && SpdpMulticastPort(1 + count) < ephemeral.first) ++count;
  return count > 0 ? DomainRange{1, count} : DomainRange{1, 199};
}

}  // namespace tessera
