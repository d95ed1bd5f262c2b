#include "gateway/http/ChangePoller.h"

#include <utility>

namespace tessera::http {

void ChangePoller::start(std::chrono::milliseconds interval, std::function<void()> poll) {
  thread_ = std::thread([this, interval, poll = std::move(poll)] {
    std::unique_lock lock(mu_);
    while (!cv_.wait_for(lock, interval, [&] { return stopping_; })) {
      lock.unlock();
      try {
        poll();
      } catch (...) {
        // A failing source is retried at the next poll.
      }
      lock.lock();
    }
  });
}

void ChangePoller::stop() noexcept {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace tessera::http
