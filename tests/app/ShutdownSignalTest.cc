// ShutdownSignal's hook registration: the hook runs once while registered, never after.
#include "app/ShutdownSignal.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <thread>

namespace tessera {
namespace {

TEST(ShutdownSignal, HookRunsOnceOnRequest) {
  ShutdownSignal shutdown;
  int calls = 0;
  const auto registration = shutdown.onShutdown([&] { ++calls; });
  EXPECT_FALSE(shutdown.requested());
  shutdown.request(SIGTERM);
  shutdown.request(SIGINT);  // a second request is ignored
  EXPECT_EQ(calls, 1);
  EXPECT_TRUE(shutdown.requested());
  EXPECT_EQ(shutdown.signalNumber(), SIGTERM);
}

TEST(ShutdownSignal, HookRegisteredAfterTheRequestRunsAtOnce) {
  ShutdownSignal shutdown;
  shutdown.request(SIGINT);
  int calls = 0;
  const auto registration = shutdown.onShutdown([&] { ++calls; });
  EXPECT_EQ(calls, 1);
}

TEST(ShutdownSignal, HookNeverRunsOnceItsRegistrationIsGone) {
  ShutdownSignal shutdown;
  int calls = 0;
  { const auto registration = shutdown.onShutdown([&] { ++calls; }); }
  shutdown.request(SIGTERM);
  EXPECT_EQ(calls, 0);
  EXPECT_TRUE(shutdown.requested());
}

TEST(ShutdownSignal, AnEarlierRegistrationDoesNotUnregisterALaterHook) {
  ShutdownSignal shutdown;
  int first = 0, second = 0;
  auto old_registration = std::make_unique<ShutdownSignal::Registration>(shutdown.onShutdown([&] { ++first; }));
  const auto registration = shutdown.onShutdown([&] { ++second; });  // replaces the first hook
  old_registration.reset();
  shutdown.request(SIGTERM);
  EXPECT_EQ(first, 0);
  EXPECT_EQ(second, 1);
}

TEST(ShutdownSignal, ARealSignalRunsTheHook) {
  ShutdownSignal shutdown;  // blocks SIGTERM in this thread; its watcher takes it
  std::atomic<int> calls{0};
  const auto registration = shutdown.onShutdown([&] { ++calls; });
  ASSERT_EQ(::kill(::getpid(), SIGTERM), 0);
  for (int i = 0; i < 100 && calls.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(shutdown.signalNumber(), SIGTERM);
}

}  // namespace
}  // namespace tessera
