#include "fusion/SamplingWarp.h"

#include <gtest/gtest.h>

#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using testing::Patch;
using testing::Wedge;

TEST(SamplingWarp, CellsInsideOneUniformRegionGetItsValueExactly) {
  SamplingWarp warp;
  GridPatch p = Patch(-10, -10, 10, 10, 0.5);
  ASSERT_TRUE(warp.warp(Wedge(2.0f, 10.0, 10.0), Pose2{}, p).ok());
  EXPECT_FLOAT_EQ(p.at(6, 0), 2.0f);    // [3, 3.5] x [0, 0.5]: inside
  EXPECT_FLOAT_EQ(p.at(6, -1), 2.0f);   // mirrored below the axis
  EXPECT_FLOAT_EQ(p.at(-6, 0), 0.0f);   // behind the sensor
  EXPECT_FLOAT_EQ(p.at(1, 8), 0.0f);    // outside the ±45° footprint
}

TEST(SamplingWarp, RadialCellsLandAtTheirRadius) {
  // Cells of 1 m along the beam with values 1, 2, 3, ...; a 0.25 m grid cell lying
  // wholly in radial cell k must read k.
  PolarModel m({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 8});
  for (int i = 0; i < 8; ++i) m.at(0, i) = static_cast<float>(i + 1);
  SamplingWarp warp;
  GridPatch p = Patch(0, -2, 36, 2, 0.25);
  ASSERT_TRUE(warp.warp(m, Pose2{}, p).ok());
  EXPECT_FLOAT_EQ(p.at(9, 0), 3.0f);   // x in [2.25, 2.5], y in [0, 0.25]: rho in ]2, 3]
  EXPECT_FLOAT_EQ(p.at(21, -1), 6.0f); // x in [5.25, 5.5]: rho in ]5, 6]
}

TEST(SamplingWarp, FollowsTheSensorPose) {
  // Sensor at (10, 5) looking north: the wedge now covers cells above it.
  SamplingWarp warp;
  GridPatch p = Patch(0, 0, 60, 60, 0.5);
  const Pose2 T_world_sensor{10.0, 5.0, M_PI / 2};
  ASSERT_TRUE(warp.warp(Wedge(-1.5f, 10.0, 10.0), T_world_sensor, p).ok());
  EXPECT_FLOAT_EQ(p.at(20, 16), -1.5f);  // (10.25, 8.25): 3.25 m ahead
  EXPECT_FLOAT_EQ(p.at(26, 10), 0.0f);   // (13.25, 5.25): beside the sensor, outside ±45°
  EXPECT_FLOAT_EQ(p.at(20, 6), 0.0f);    // (10.25, 3.25): behind
}

TEST(SamplingWarp, PartlyCoveredCellGetsItsAreaFraction) {
  // With the sensor at x = -0.5, world cell [1, 2] x [1, 2] is [1.5, 2.5] x [1.0, 2.0]
  // in the sensor frame, cut by the footprint edge y = x; the part with
  // y <= x has area 0.875 (1 - ∫_{1.5}^{2} (2 - x) dx). Fine radial cells force the
  // maximum of 16×16 samples; a straight edge misclassifies at most one lattice row
  // of 16 samples, so the error is at most 16/256 = 1/16.
  SamplingWarpOptions o;
  o.max_samples_per_axis = 16;
  SamplingWarp warp(o);
  GridPatch p = Patch(0, 0, 4, 4, 1.0);
  ASSERT_TRUE(warp.warp(Wedge(4.0f, 10.0, 0.001), Pose2{-0.5, 0.0, 0.0}, p).ok());
  EXPECT_NEAR(p.at(1, 1) / 4.0f, 0.875, 1.0 / 16);
}

TEST(SamplingWarp, FootprintBoundsTheSector) {
  PolarModel m = Wedge(1.0f, 10.0, 1.0);
  const CellBounds b = ModelFootprint(m, Pose2{}, 1.0);
  // ±45° wedge of radius 10: x in [0, 10], y in [-7.07, 7.07], plus a cell of margin.
  EXPECT_LE(b.min_x, 0);
  EXPECT_GE(b.max_x, 10);
  EXPECT_LE(b.min_y, -8);
  EXPECT_GE(b.max_y, 8);
  EXPECT_LE(b.max_x - b.min_x, 14);
  EXPECT_TRUE(ModelFootprint(PolarModel({0, 0, 1, 0.1}, {0, 1, 5}), Pose2{}, 1.0).empty());
}

TEST(SamplingWarp, FootprintOfARotatedSensorHoldsItsWholeArc) {
  // A 180° scan at an oblique yaw: its arc reaches furthest along world axes that are
  // not the sensor's; every point of the arc must lie inside the footprint.
  PolarModel m({-M_PI / 2, M_PI / 360, 361, M_PI / 360}, {0.0, 0.1, 100});
  for (int b = 0; b < 361; ++b) m.at(b, 99) = 1.0f;
  for (double yaw : {-1.08, 0.3, 2.5, -2.9}) {
    const Pose2 T{3.0, -2.0, yaw};
    const CellBounds fp = ModelFootprint(m, T, 0.05);
    for (int b = 0; b < 361; ++b) {
      const double a = m.beams().angleOf(b) + yaw;
      const double x = 3.0 + 10.0 * std::cos(a), y = -2.0 + 10.0 * std::sin(a);
      EXPECT_GE(std::floor(x / 0.05), fp.min_x) << "yaw " << yaw << " beam " << b;
      EXPECT_LT(std::floor(x / 0.05), fp.max_x) << "yaw " << yaw << " beam " << b;
      EXPECT_GE(std::floor(y / 0.05), fp.min_y) << "yaw " << yaw << " beam " << b;
      EXPECT_LT(std::floor(y / 0.05), fp.max_y) << "yaw " << yaw << " beam " << b;
    }
  }
}

}  // namespace
}  // namespace tessera
