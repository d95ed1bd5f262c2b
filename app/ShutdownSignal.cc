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
  std::lock_guard<std::mutex> lock(mu_);
  if (requested_.exchange(true)) return;
  signal_ = signal_number;
  if (hook_) hook_();  // under the lock, so that ~Registration waits for it
}

ShutdownSignal::Registration ShutdownSignal::onShutdown(std::function<void()> f) {
  std::lock_guard<std::mutex> lock(mu_);
  hook_ = std::move(f);
  ++hook_id_;
  if (requested_.load() && hook_) hook_();
  return Registration(this, hook_id_);
}

ShutdownSignal::Registration::~Registration() {
  if (owner_ == nullptr) return;
  std::lock_guard<std::mutex> lock(owner_->mu_);
  if (owner_->hook_id_ == id_) owner_->hook_ = nullptr;
}

}  // namespace tessera
