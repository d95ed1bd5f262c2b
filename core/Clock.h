#pragma once
// The two clocks every process reads, in integer nanoseconds: the wall clock (stamps a
// sample carries across hosts; Unix epoch) and the monotonic one (durations, rates,
// deadlines; never jumps with the wall clock).
#include <chrono>
#include <cstdint>

namespace tessera {

inline int64_t WallClockNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

inline int64_t MonotonicClockNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace tessera
