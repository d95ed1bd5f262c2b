// RunSimLaserSource (components/SimLaserSource.h): ticks of the vehicle clock, max_scans.
#include "components/SimLaserSource.h"

#include <gtest/gtest.h>

#include "components/FakeSensorModelSink.h"

namespace tessera {
namespace {

LaserModelBuilder Dirac() {
  auto b = LaserModelBuilder::Create({});
  return std::move(*b);
}

TEST(SimLaserSource, PublishesOneScanPerTickUpToMaxScans) {
  FakeSensorModelSink sink;
  LaserPipeline p("sim0", Dirac(), sink);
  SimLaserSourceOptions o;
  o.corner = 2;
  o.rate_hz = 75.0;
  o.max_scans = 3;
  std::stop_source stop;
  RunSimLaserSource(o, p, stop.get_token());
  ASSERT_EQ(sink.samples.size(), 3u);
  EXPECT_EQ(sink.samples[0].model.beams().beam_count, 361);
  // The car moves between ticks.
  EXPECT_NE(sink.samples[0].T_world_vehicle.x_m, sink.samples[2].T_world_vehicle.x_m);
}

TEST(SimLaserSource, AStopEndsItBeforeAnyScan) {
  FakeSensorModelSink sink;
  LaserPipeline p("sim0", Dirac(), sink);
  std::stop_source stop;
  stop.request_stop();
  RunSimLaserSource({}, p, stop.get_token());
  EXPECT_TRUE(sink.samples.empty());
}

}  // namespace
}  // namespace tessera
