// LaserPipeline (components/LaserPipeline.h): a scan's model into the sink, counted.
#include "components/LaserPipeline.h"

#include <gtest/gtest.h>

#include "components/FakeSensorModelSink.h"

namespace tessera {
namespace {

LaserScan FourBeams() {
  LaserScan s;
  s.geometry = BeamGeometry{-0.1, 0.05, 4, 0.05};
  s.ranges_m = {1.0f, 2.0f, 81.91f, -1.0f};
  s.T_world_vehicle = Pose2{1.0, 2.0, 0.5};
  s.T_vehicle_sensor = Pose2{0.2, 0.0, 0.0};
  return s;
}

LaserModelBuilder Builder(const std::string& elementary = "dirac") {
  LaserModelOptions o;
  o.elementary = elementary;
  auto b = LaserModelBuilder::Create(o);
  EXPECT_TRUE(b.ok()) << (b.ok() ? "" : b.error().ToString());
  return std::move(*b);
}

TEST(LaserPipeline, PublishesTheModelWithTheScansPoses) {
  FakeSensorModelSink sink;
  LaserPipeline p("s1", Builder(), sink);
  p.publish(FourBeams());
  ASSERT_EQ(sink.samples.size(), 1u);
  EXPECT_DOUBLE_EQ(sink.samples[0].T_world_vehicle.x_m, 1.0);
  EXPECT_DOUBLE_EQ(sink.samples[0].T_vehicle_sensor.x_m, 0.2);
  EXPECT_EQ(sink.samples[0].model.beams().beam_count, 4);
  const LaserCounters c = p.counters();
  EXPECT_EQ(c.published, 1u);
  EXPECT_EQ(c.scans_rejected, 0u);
  EXPECT_EQ(c.beams_invalid, 1u);
  EXPECT_EQ(c.beams_no_return, 1u);
}

TEST(LaserPipeline, CountsScansWhoseModelOrEncodingFails) {
  FakeSensorModelSink sink;
  LaserPipeline p("s1", Builder("gaussian"), sink);
  LaserScan bad = FourBeams();
  bad.geometry.beam_count = 0;  // no beams: no model
  p.publish(bad);
  sink.failNext(1);
  p.publish(FourBeams());
  p.publish(FourBeams());
  EXPECT_EQ(sink.samples.size(), 1u);
  EXPECT_EQ(p.counters().scans_rejected, 2u);
  EXPECT_EQ(p.counters().published, 1u);
}

TEST(LaserModelBuilder, RefusesAnUnknownElementaryModel) {
  LaserModelOptions o;
  o.elementary = "lorentzian";
  EXPECT_FALSE(LaserModelBuilder::Create(o).ok());
}

}  // namespace
}  // namespace tessera
