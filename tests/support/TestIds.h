#pragma once
// DDS domain ids and TCP ports for test processes that CTest runs side by side.
//
// A domain derived from the pid (base + pid % n) is shared with another test now and
// then, and two deployments on one domain fuse each other's sensors. Here a claim is
// an exclusive flock() on /tmp/tessera-test-ids/<kind>-<id>.lock, held until the
// process exits: the kernel drops it even when the test is SIGKILLed, and the
// descriptor is inherited by the `tessera` children a test starts, so an id stays
// taken while any of them still runs.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "support/TestDomains.h"

namespace tessera {

// The free id in [first, first + count) that was claimed longest ago (by the lock file's
// mtime; never claimed counts as oldest), so that ids are reused as late as possible: a
// test that SIGKILLs its processes leaves their shared-memory ports in /dev/shm, and the
// next deployment on that domain (same ports) has been seen to lose samples into them.
// Every call claims a new id. Aborts (with a message) when all are taken: a test cannot
// run without one.
inline int ClaimTestId(const char* kind, int first, int count) {
  const std::string dir = "/tmp/tessera-test-ids";
  if (::mkdir(dir.c_str(), 01777) != 0 && errno != EEXIST) {
    std::perror(("ClaimTestId: mkdir " + dir).c_str());
    std::abort();
  }
  auto path_of = [&](int id) { return dir + "/" + kind + "-" + std::to_string(id) + ".lock"; };
  std::vector<std::pair<int64_t, int>> order;  // (last claimed, ns since the epoch; id)
  for (int id = first; id < first + count; ++id) {
    struct stat st {};
    const int64_t claimed = ::stat(path_of(id).c_str(), &st) == 0
                                ? static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec
                                : -1;
    order.emplace_back(claimed, id);
  }
  std::sort(order.begin(), order.end());
  for (const auto& [claimed, id] : order) {
    const int fd = ::open(path_of(id).c_str(), O_RDWR | O_CREAT, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      ::futimens(fd, nullptr);  // now: the last to be claimed again
      return id;                // fd stays open: that is the claim
    }
    ::close(fd);
  }
  std::fprintf(stderr, "ClaimTestId: every %s id in [%d, %d) is taken\n", kind, first, first + count);
  std::abort();
}

// A DDS domain no other test process holds, among those whose discovery port no
// process can hold by chance (tests/support/TestDomains.h: 1..101 with Linux's default
// ephemeral range). Domain 0 is the demos'; 215..232 are the viewer test's
// (tests/integration/viewer_test.mjs: Node has no flock(), and it runs once per
// suite), above the ephemeral range; 232 is the highest whose RTPS ports,
// 7400 + 250 * domain + offsets, stay below 65536.
inline int ClaimTestDomain() {
  const DomainRange safe = SafeTestDomains();
  return ClaimTestId("domain", safe.first, safe.count);
}

// A TCP port in [first, first + count) that no other test process holds (other programs
// may still use it: only for tests that cannot ask the kernel for port 0).
inline int ClaimTestPort(int first, int count) { return ClaimTestId("port", first, count); }

}  // namespace tessera
