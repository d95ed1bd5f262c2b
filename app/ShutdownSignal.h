#pragma once
// SIGINT/SIGTERM without a signal handler: the signals are blocked in every thread
// and a watcher thread takes them with sigtimedwait, then runs the shutdown hook
// (typically: trigger a DDS GuardCondition that the main WaitSet is attached to).
// Construct it first in main, before any other thread exists, so all inherit the mask.
#include <atomic>
#include <functional>
#include <mutex>
#include <thread>

namespace tessera {

class ShutdownSignal {
 public:
  ShutdownSignal();
  ~ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;

  bool requested() const { return requested_.load(); }
  int signalNumber() const { return signal_.load(); }
  // Runs f now if a signal already arrived, else once when one does.
  void onShutdown(std::function<void()> f);
  // Requests shutdown from inside the program (same path as a signal).
  void request(int signal_number = 0);

 private:
  void run();
  std::atomic<bool> requested_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int> signal_{0};
  std::mutex mu_;
  std::function<void()> hook_;
  std::thread watcher_;
};

}  // namespace tessera
