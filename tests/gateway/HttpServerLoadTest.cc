// The HTTP server under connection load (gateway/HttpServer.h, http::Listener):
// idle and slow connections cost a socket and a timer, never a thread, so a normal
// client is answered while 1,000 idle and 100 slow (1 byte/s) connections are held
// from loopback; connections beyond max_connections are closed at accept, counted.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "tests/gateway/http/HttpServerFixture.h"
#include "tests/support/WaitUntil.h"

namespace tessera {
namespace {

using namespace http_test;
using namespace std::chrono_literals;

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

// The soft descriptor limit raised to at least `n` (client and server share this
// process); false when the hard limit does not allow it.
bool RaiseDescriptorLimit(rlim_t n) {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return false;
  if (lim.rlim_cur >= n) return true;
  if (lim.rlim_max != RLIM_INFINITY && lim.rlim_max < n) return false;
  lim.rlim_cur = n;
  return setrlimit(RLIMIT_NOFILE, &lim) == 0;
}

struct Held {
  std::vector<int> fds;
  ~Held() {
    for (int fd : fds) ::close(fd);
  }
};

TEST(HttpServerLoad, NormalClientIsAnsweredBesideIdleAndSlowConnections) {
  constexpr int kIdle = 1000, kSlow = 100;
  if (!RaiseDescriptorLimit(2 * (kIdle + kSlow) + 512))
    GTEST_SKIP() << "the hard RLIMIT_NOFILE is below the " << 2 * (kIdle + kSlow) + 512
                 << " descriptors this test needs (client and server in one process)";
  FakeSource source;
  auto server = StartOrDie(source);  // the defaults: 4 threads, 10 s to send a head
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  Held idle, slow;
  for (int i = 0; i < kIdle; ++i) {
    const int fd = Connect(port);
    ASSERT_GE(fd, 0) << "connection " << i;
    idle.fds.push_back(fd);
  }
  for (int i = 0; i < kSlow; ++i) {
    const int fd = Connect(port);
    ASSERT_GE(fd, 0);
    slow.fds.push_back(fd);
  }
  // The slow ones send their request a byte a second (it would take 40 s: they
  // are still sending when the test ends, within the 10 s timeout).
  const std::string trickle = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  std::atomic<bool> stop{false};
  std::thread slowpoke([&] {
    for (size_t i = 0; !stop && i < trickle.size(); ++i) {
      for (int fd : slow.fds) ::send(fd, &trickle[i], 1, MSG_NOSIGNAL | MSG_DONTWAIT);
      for (int k = 0; k < 20 && !stop; ++k) std::this_thread::sleep_for(50ms);
    }
  });
  // Every connection is open at the server before the normal client starts.
  WaitUntil(10, [&] { return server->counters().connections_open >= static_cast<uint64_t>(kIdle + kSlow); });
  EXPECT_GE(server->counters().connections_open, static_cast<uint64_t>(kIdle + kSlow));

  std::vector<double> ms;
  int failed = 0;
  const auto until = std::chrono::steady_clock::now() + 4s;
  for (int i = 0; std::chrono::steady_clock::now() < until || i < 100; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const Reply r = Get(port, i % 2 == 0 ? "/tiles/0/0/0.png" : "/api/status");
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (r.status != 200) ++failed;
  }
  stop = true;
  slowpoke.join();
  std::sort(ms.begin(), ms.end());
  const double p50 = ms[ms.size() / 2], p99 = ms[ms.size() * 99 / 100], worst = ms.back();
  std::printf("normal client beside %d idle + %d slow connections: %zu requests, p50 %.2f ms, p99 %.2f ms, max %.2f ms\n",
              kIdle, kSlow, ms.size(), p50, p99, worst);
  EXPECT_EQ(failed, 0) << "requests not answered 200";
  // The target. Sanitized builds run several times slower: there the test
  // checks that every request is answered, not how fast.
  if (!kSanitized) {
    EXPECT_LE(p99, 100.0) << "p99 of " << ms.size() << " requests";
  }
  EXPECT_EQ(server->counters().connections_refused, 0u);
}

TEST(HttpServerLoad, ConnectionsBeyondTheLimitAreClosedAtAcceptAndCounted) {
  FakeSource source;
  HttpServerOptions o;
  o.max_connections = 16;
  auto server = StartOrDie(source, o);
  ASSERT_NE(server, nullptr);
  const int port = server->port();
  Held held;
  for (int i = 0; i < 16; ++i) held.fds.push_back(Connect(port));
  WaitUntil(5, [&] { return server->counters().connections_open >= 16; });
  ASSERT_EQ(server->counters().connections_open, 16u);
  // The 17th is accepted and closed at once: no answer, an orderly close.
  const Reply refused = Get(port, "/api/status");
  EXPECT_EQ(refused.status, 0) << refused.head;
  EXPECT_GE(server->counters().connections_refused, 1u);
  // Once the held ones go, the server answers again.
  for (int fd : held.fds) ::close(fd);
  held.fds.clear();
  WaitUntil(5, [&] { return server->counters().connections_open == 0; });
  EXPECT_EQ(Get(port, "/api/status").status, 200);
}

}  // namespace
}  // namespace tessera
