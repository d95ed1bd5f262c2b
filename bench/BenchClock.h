#pragma once
// The clocks every benchmark reads: wall time (steady) and the CPU time of the whole
// process (all threads), which on a machine shared with other work measures the work
// itself while wall times grow with the load.
#include <time.h>

#include <chrono>
#include <cstdint>

#include "core/Clock.h"

namespace tessera {

inline int64_t BenchMonotonicNs() { return MonotonicClockNs(); }
inline int64_t BenchWallClockNs() { return WallClockNs(); }
inline int64_t ProcessCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}
inline double MsSince(int64_t monotonic_t0_ns) { return static_cast<double>(BenchMonotonicNs() - monotonic_t0_ns) * 1e-6; }
inline double CpuMsSince(int64_t cpu_t0_ns) { return static_cast<double>(ProcessCpuNs() - cpu_t0_ns) * 1e-6; }

}  // namespace tessera
