#include "app/ShutdownSignal.h"

#include <csignal>
#include <ctime>

namespace tessera {

namespace {
sigset_t ShutdownSet() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}
}  // namespace

ShutdownSignal::ShutdownSignal() {
  sigset_t set = ShutdownSet();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  watcher_ = std::thread([this] { run(); });
}

ShutdownSignal::~ShutdownSignal() {
  stop_ = true;
  if (watcher_.joinable()) watcher_.join();
}

void ShutdownSignal::run() {
  sigset_t set = ShutdownSet();
  const timespec tick{0, 100 * 1000 * 1000};  // lets the destructor stop the watcher
  while (!stop_.load()) {
    const int sig = sigtimedwait(&set, nullptr, &tick);
    if (sig > 0) request(sig);
  }
}

void ShutdownSignal::request(int signal_number) {
  std::function<void()> hook;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (requested_.exchange(true)) return;
    signal_ = signal_number;
    hook = hook_;
  }
  if (hook) hook();
}

void ShutdownSignal::onShutdown(std::function<void()> f) {
  bool run_now = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    hook_ = f;
    run_now = requested_.load();
  }
  if (run_now && f) f();
}

}  // namespace tessera
