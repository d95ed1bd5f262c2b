#include "core/PolarModel.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

BeamGeometry Sick() { return {-M_PI / 2, M_PI / 360, 361, M_PI / 360}; }

TEST(PolarModel, StartsWithoutInformation) {
  PolarModel m(Sick(), {0.0, 0.05, 100});
  EXPECT_EQ(m.extent(0), 0);
  EXPECT_EQ(m.informativeRange(), 0.0);
}

TEST(PolarModel, ExtentAndInformativeRange) {
  PolarModel m(Sick(), {0.0, 0.05, 100});
  m.at(10, 39) = 2.0f;
  m.at(20, 9) = -1.0f;
  EXPECT_EQ(m.extent(10), 40);
  EXPECT_EQ(m.extent(20), 10);
  EXPECT_NEAR(m.informativeRange(), 40 * 0.05, 1e-12);
  EXPECT_NEAR(m.beams().angleOf(360), M_PI / 2, 1e-12);
}

TEST(PolarModel, GeometryValidationNamesTheProblem) {
  BeamGeometry g = Sick();
  g.beam_count = 0;
  EXPECT_FALSE(g.validate().ok());
  g = Sick();
  g.beam_aperture_rad = NAN;
  EXPECT_FALSE(g.validate().ok());
  g = Sick();
  g.angle_increment_rad = 0.1;  // 361 beams * 0.1 rad is more than a turn
  EXPECT_FALSE(g.validate().ok());
  RadialGeometry r{0.0, 0.05, 70000};
  auto s = r.validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("cell_count"), std::string::npos);
  EXPECT_TRUE(Sick().validate().ok());
}

}  // namespace
}  // namespace tessera
