#include "fusion/ThreadCpu.h"

#include <ctime>

namespace tessera {

namespace {
std::optional<int64_t> ReadNs(clockid_t clock) {
  timespec ts{};
  if (clock_gettime(clock, &ts) != 0) return std::nullopt;
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
}  // namespace

std::optional<int64_t> ThreadCpuNs(pthread_t thread) {
  clockid_t clock;
  if (pthread_getcpuclockid(thread, &clock) != 0) return std::nullopt;
  return ReadNs(clock);
}

int64_t ProcessCpuNs() { return ReadNs(CLOCK_PROCESS_CPUTIME_ID).value_or(0); }

}  // namespace tessera
