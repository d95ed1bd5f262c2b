#pragma once
// SIGINT/SIGTERM without a signal handler: the signals are blocked in every thread
// and a watcher thread takes them with sigtimedwait, then runs the shutdown hook
// (typically: trigger a DDS GuardCondition that the main WaitSet is attached to).
// Construct it first in main, before any other thread exists, so all inherit the mask.
#include <atomic>
#include <cstdint>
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

  // Unregisters its hook when it goes, waiting for a call of it in progress: after
  // that the hook never runs, so it may capture what the registering scope owns (the
  // fusion's GuardCondition used to be set by a signal after that scope had ended).
  class [[nodiscard]] Registration {
   public:
    Registration(ShutdownSignal* owner, uint64_t id) : owner_(owner), id_(id) {}
    Registration(Registration&& other) noexcept : owner_(other.owner_), id_(other.id_) { other.owner_ = nullptr; }
    Registration& operator=(Registration&&) = delete;
    Registration(const Registration&) = delete;
    ~Registration();

   private:
    ShutdownSignal* owner_;
    uint64_t id_;  // of the hook it registered: a later registration's hook is not its to clear
  };

  bool requested() const { return requested_.load(); }
  int signalNumber() const { return signal_.load(); }
  // Runs f now if a signal already arrived, else once when one does, as long as the
  // registration lives. One hook at a time (a new one replaces it). f runs with an
  // internal lock held: it must not call back into this object.
  Registration onShutdown(std::function<void()> f);
  // Requests shutdown from inside the program (same path as a signal).
  void request(int signal_number = 0);

 private:
  void run();
  std::atomic<bool> requested_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int> signal_{0};
  std::mutex mu_;
  std::function<void()> hook_;
  uint64_t hook_id_ = 0;
  std::thread watcher_;
};

}  // namespace tessera
