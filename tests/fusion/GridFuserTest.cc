#include "fusion/GridFuser.h"

#include <gtest/gtest.h>

#include "fusion/SamplingWarp.h"

namespace tessera {
namespace {

SensorModelSample Sample(const std::string& id, uint64_t seq, float v) {
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.model = PolarModel({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 4});
  for (int i = 0; i < 4; ++i) s.model.at(0, i) = v;
  return s;
}

GridFuser MakeFuser() {
  GridFuserOptions o;
  o.cell_m = 0.5;
  o.clamp_log_odds = 7.0f;
  return GridFuser(o, std::make_unique<SamplingWarp>());
}

TEST(GridFuser, SumsAcrossSensorsAndTimeThenClamps) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 1, 2.0f)).ok());
  ASSERT_TRUE(f.fuse(Sample("b", 1, 1.5f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), 3.5f);  // (2.25, 0.25): inside both
  ASSERT_TRUE(f.fuse(Sample("a", 2, 6.0f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), 7.0f);  // clamped
  EXPECT_TRUE(std::isnan(f.grid().get(-4, 0)));  // behind: never observed
  EXPECT_EQ(f.counters().fused, 3u);
  EXPECT_EQ(f.sensors().at("a").fused, 2u);
}

TEST(GridFuser, RejectsDuplicatesAndOutOfOrderWithoutTouchingTheMap) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 5, 1.0f)).ok());
  const float before = f.grid().get(4, 0);
  auto dup = f.fuse(Sample("a", 5, 1.0f));
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error().message.find("out of order"), std::string::npos);
  EXPECT_FALSE(f.fuse(Sample("a", 3, 1.0f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), before);
  EXPECT_EQ(f.sensors().at("a").out_of_order, 2u);
  EXPECT_EQ(f.counters().rejected, 2u);
  // A restarted sensor process starts again at sequence 1.
  EXPECT_TRUE(f.fuse(Sample("a", 1, 1.0f)).ok());
}

TEST(GridFuser, RejectsNaNModelsWhole) {
  GridFuser f = MakeFuser();
  SensorModelSample s = Sample("a", 1, 1.0f);
  s.model.at(0, 3) = NAN;
  EXPECT_FALSE(f.fuse(s).ok());
  EXPECT_EQ(f.grid().chunkCount(), 0u);  // nothing half-applied
}

TEST(GridFuser, RejectsNonFinitePosesAndHugeFootprints) {
  GridFuser f = MakeFuser();
  SensorModelSample s = Sample("a", 1, 1.0f);
  s.T_world_vehicle.x_m = INFINITY;
  EXPECT_FALSE(f.fuse(s).ok());
  SensorModelSample big;
  big.sensor_id = "b";
  big.sequence = 1;
  big.model = PolarModel({0.0, 0.0, 1, M_PI}, {0.0, 10.0, 60000});  // 600 km
  big.model.at(0, 59999) = 1.0f;
  auto r = f.fuse(big);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(f.grid().chunkCount(), 0u);
}

TEST(GridFuser, InfiniteUpdatesSaturateAtTheClamp) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 1, -INFINITY)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), -7.0f);
}

}  // namespace
}  // namespace tessera
