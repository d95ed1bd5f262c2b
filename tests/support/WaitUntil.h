#pragma once
// Polling for the tests that watch other processes: a condition, checked every 20 ms.
#include <chrono>
#include <functional>
#include <thread>

namespace tessera {

// Polls `done` every 20 ms until it returns true or timeout_s passes; its last answer.
inline bool WaitUntil(double timeout_s, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

inline double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace tessera
