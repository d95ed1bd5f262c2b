#pragma once
// The two clocks of the fusion service: the wall clock (sensor stamps, published
// stamps) and the monotonic one (rates, health, publication periods). A value type,
// so that a test can drive the service with clocks of its own.
#include <chrono>
#include <cstdint>
#include <functional>

namespace tessera {

struct FusionClock {
  std::function<int64_t()> wall_ns;
  std::function<int64_t()> monotonic_ns;

  static FusionClock System() {
    return {[] {
              return std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                  .count();
            },
            [] {
              return std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::steady_clock::now().time_since_epoch())
                  .count();
            }};
  }
};

}  // namespace tessera
