#include "components/SimLaserSource.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"
#include "core/Clock.h"

namespace tessera {
void RunSimLaserSource(const SimLaserSourceOptions& o, LaserPipeline& pub, std::stop_token stop) {
  static const SimWorld world = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  SimulatedLaserOptions lo;
  lo.seed = 1 + static_cast<uint64_t>(o.corner);  // fixed per sensor: replays are deterministic
  SimulatedLaser laser(world, lo, CornerMounts()[static_cast<size_t>(o.corner)]);
  const int64_t period_ns = static_cast<int64_t>(1e9 / o.rate_hz);
  const int64_t epoch = o.epoch_ns != 0 ? o.epoch_ns : WallClockNs();
  std::fprintf(stderr, "tessera laser %s: simulated SICK LMS-291 at corner %d, %.1f Hz, seed %llu\n",
               pub.sensorId().c_str(), o.corner, o.rate_hz, static_cast<unsigned long long>(lo.seed));
  int64_t k = std::max<int64_t>(0, (WallClockNs() - epoch) / period_ns + 1);
  while (!stop.stop_requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.published()) < o.max_scans)) {
    const int64_t tick_ns = epoch + k * period_ns;
    const int64_t wait = tick_ns - WallClockNs();
    if (wait > 0) pub.sleepUntil(std::chrono::steady_clock::now() + std::chrono::nanoseconds(wait));
    if (stop.stop_requested()) break;
    const double t_s = static_cast<double>(tick_ns - epoch) * 1e-9;
    pub.publish(laser.scan(path.at(t_s), t_s));
    // Skip ticks we are late for rather than bunching up (a real sensor does not wait).
    k = std::max(k + 1, (WallClockNs() - epoch) / period_ns + 1);
  }
}

}  // namespace tessera
