#pragma once
// The server's background thread: runs a function every interval until stopped.
// Without it, WebSocket clients would hear of changes only when some request
// happened to sync. An exception from the function is dropped (retried next time).
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace tessera::http {

class ChangePoller {
 public:
  ChangePoller() = default;
  ~ChangePoller() { stop(); }
  ChangePoller(const ChangePoller&) = delete;
  ChangePoller& operator=(const ChangePoller&) = delete;

  // Once. The first call is one interval after this.
  void start(std::chrono::milliseconds interval, std::function<void()> poll);
  // Wakes the thread and joins it; no call starts after this returns.
  void stop() noexcept;

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace tessera::http
