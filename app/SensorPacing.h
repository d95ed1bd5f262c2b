#pragma once
// Waiting between readings in a sensor process (laser, depth), shared by both.
#include <algorithm>
#include <chrono>
#include <thread>

#include <fastdds/dds/publisher/DataWriter.hpp>

#include "app/ShutdownSignal.h"

namespace tessera {

// Sleeps until t or shutdown. While it waits it asserts the writer's liveliness
// every 250 ms: sensor models use MANUAL_BY_TOPIC liveliness with a 1 s lease
// (dds/DdsContext.cc), which a write asserts, so a sensor slower than 1 Hz (a log
// replayed at its recorded rate, a paced depth camera) would otherwise be reported
// dead between its readings. Liveliness then means "the process runs"; silence is
// judged separately by fusion against the sensor's own rate (fusion/SensorHealth.h).
inline void SleepUntilOrShutdown(std::chrono::steady_clock::time_point t, const ShutdownSignal& shutdown,
                                 eprosima::fastdds::dds::DataWriter& keep_alive) {
  auto last_assert = std::chrono::steady_clock::now();
  while (!shutdown.requested()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= t) break;
    if (now - last_assert >= std::chrono::milliseconds(250)) {
      keep_alive.assert_liveliness();
      last_assert = now;
    }
    std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(t - now, std::chrono::milliseconds(50)));
  }
}

}  // namespace tessera
