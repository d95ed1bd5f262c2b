#pragma once
// CPU time the OS has charged to a thread or to the whole process, from their CPU
// clocks (clock_gettime): what fusion's stage times (fusion/StageTimes.h) are held
// against at exit.
#include <pthread.h>

#include <cstdint>
#include <optional>

namespace tessera {

// The thread must be running (not yet joined); nullopt when its clock cannot be read.
std::optional<int64_t> ThreadCpuNs(pthread_t thread);
int64_t ProcessCpuNs();

}  // namespace tessera
