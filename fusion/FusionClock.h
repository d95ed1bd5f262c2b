#pragma once
// The two clocks of the fusion service: the wall clock (sensor stamps, published
// stamps) and the monotonic one (rates, health, publication periods). A value type,
// so that a test can drive the service with clocks of its own.
#include <cstdint>
#include <functional>

#include "core/Clock.h"

namespace tessera {

struct FusionClock {
  std::function<int64_t()> wall_ns;
  std::function<int64_t()> monotonic_ns;

  static FusionClock System() { return {WallClockNs, MonotonicClockNs}; }
};

}  // namespace tessera
