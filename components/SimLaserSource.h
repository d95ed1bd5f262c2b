#pragma once
// `tessera laser --source sim`: the simulated SICK LMS-291 at one corner of the car
// driving the built-in car park loop (components/SimWorld.h), one scan per tick of
// the vehicle clock.
#include <cstdint>
#include <stop_token>

#include "components/LaserPipeline.h"

namespace tessera {

struct SimLaserSourceOptions {
  int corner = 0;        // CornerMounts() index: 0 front-left, 1 rear-left, 2 rear-right, 3 front-right
  int64_t epoch_ns = 0;  // vehicle clock origin shared by the simulated sensors of one car; 0: now
  double rate_hz = 10.0;
  int64_t max_scans = 0;  // published scans; 0: no limit
};

// Runs until a stop or max_scans. Ticks it is late for are skipped, as a real sensor
// does not wait.
void RunSimLaserSource(const SimLaserSourceOptions& options, LaserPipeline& pipeline, std::stop_token stop);

}  // namespace tessera
