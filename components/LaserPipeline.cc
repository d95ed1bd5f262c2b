#include "components/LaserPipeline.h"

#include <cstdio>

namespace tessera {

void LaserPipeline::publish(const LaserScan& scan) {
  ModelBuildStats stats;
  int beyond = 0;
  auto model = builder_.build(scan, &stats, &beyond);
  c_.beams_beyond_model += static_cast<uint64_t>(beyond);
  c_.beams_invalid += static_cast<uint64_t>(stats.beams_invalid);
  c_.beams_no_return += static_cast<uint64_t>(stats.beams_no_return);
  if (!model) {
    ++c_.scans_rejected;
    std::fprintf(stderr, "tessera laser %s: scan dropped: %s\n", sensor_id_.c_str(), model.error().ToString().c_str());
    return;
  }
  SensorModelSample s;
  s.stamp_ns = scan.stamp_ns;
  s.T_vehicle_sensor = scan.T_vehicle_sensor;
  s.T_world_vehicle = scan.T_world_vehicle;
  s.model = std::move(*model);
  if (auto st = sink_.publish(std::move(s)); !st) {
    ++c_.scans_rejected;
    std::fprintf(stderr, "tessera laser %s: scan dropped: %s\n", sensor_id_.c_str(), st.error().ToString().c_str());
  }
}

LaserCounters LaserPipeline::counters() const {
  LaserCounters c = c_;
  c.published = sink_.published();
  c.write_failures = sink_.writeFailures();
  return c;
}

}  // namespace tessera
