// The sector a sensor's beams cover (fusion/FieldOfView.h).
#include "fusion/FieldOfView.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tessera {
namespace {

TEST(FieldOfView, SpansFromTheFirstBeamToTheLastWidenedByHalfAnAperture) {
  // A SICK LMS-291: 181 beams of 1 degree from -90 degrees.
  const double deg = M_PI / 180.0;
  const FieldOfView f = FieldOfViewOf({-90 * deg, 1 * deg, 181, 1 * deg});
  EXPECT_NEAR(f.first_angle_rad, -90.5 * deg, 1e-12);
  EXPECT_NEAR(f.span_rad, 181 * deg, 1e-12);
}

TEST(FieldOfView, BeamsListedClockwiseGiveTheSameSector) {
  const FieldOfView ccw = FieldOfViewOf({-0.5, 0.25, 5, 0.1});
  const FieldOfView cw = FieldOfViewOf({0.5, -0.25, 5, 0.1});
  EXPECT_NEAR(cw.first_angle_rad, ccw.first_angle_rad, 1e-12);
  EXPECT_NEAR(cw.span_rad, ccw.span_rad, 1e-12);
  EXPECT_NEAR(ccw.first_angle_rad, -0.55, 1e-12);
}

TEST(FieldOfView, AtMostAFullTurn) {
  // 360 beams of 1 degree, each 2 degrees wide: the span would exceed 2 pi.
  const double deg = M_PI / 180.0;
  const FieldOfView f = FieldOfViewOf({0.0, 1 * deg, 360, 2 * deg});
  EXPECT_DOUBLE_EQ(f.span_rad, 2.0 * M_PI);
  EXPECT_DOUBLE_EQ(f.first_angle_rad, 0.0);
}

TEST(FieldOfView, OneBeamIsItsAperture) {
  const FieldOfView f = FieldOfViewOf({0.3, 0.0, 1, 0.2});
  EXPECT_NEAR(f.first_angle_rad, 0.2, 1e-12);
  EXPECT_NEAR(f.span_rad, 0.2, 1e-12);
}

}  // namespace
}  // namespace tessera
