#include "fusion/RollingWindow.h"

#include <gtest/gtest.h>

namespace tessera {
namespace {

TEST(RollingWindow, CentresOnTheVehicleInWholeSteps) {
  RollingWindow w({}, 0.05);  // 60 m x 30 m, steps of 64 cells
  EXPECT_FALSE(w.placed());
  EXPECT_EQ(w.follow(10.0, 5.0), WindowChange::kMoved);
  EXPECT_EQ(w.widthCells(), 1200);
  EXPECT_EQ(w.heightCells(), 600);
  const CellBounds b = w.bounds();
  EXPECT_EQ(b.max_x - b.min_x, 1200);
  EXPECT_EQ(b.min_x % 64, 0);
  EXPECT_EQ(b.min_y % 64, 0);
  // The vehicle's cell (200, 100) lies within one step of the centre.
  EXPECT_LE(std::abs(200 - (b.min_x + 600)), 32);
  EXPECT_LE(std::abs(100 - (b.min_y + 300)), 32);
  EXPECT_DOUBLE_EQ(w.originX_m(), b.min_x * 0.05);
}

TEST(RollingWindow, StaysPutWithinAStepThenShiftsByWholeSteps) {
  RollingWindow w({}, 0.05);
  w.follow(0.0, 0.0);
  const CellBounds b0 = w.bounds();
  EXPECT_EQ(w.follow(3.0, -3.0), WindowChange::kUnchanged);  // 60 cells: within a 64-cell step
  EXPECT_EQ(w.bounds().min_x, b0.min_x);
  EXPECT_EQ(w.follow(10.0, 0.0), WindowChange::kMoved);
  EXPECT_EQ((w.bounds().min_x - b0.min_x) % 64, 0);
  EXPECT_GT(w.bounds().min_x, b0.min_x);
  EXPECT_EQ(w.bounds().min_y, b0.min_y);
  EXPECT_EQ(w.follow(NAN, 0.0), WindowChange::kUnchanged);
}

TEST(RollingWindow, OptionsAreValidated) {
  EXPECT_FALSE((RollingWindowOptions{0.0, 30.0, 64}).validate(0.05).ok());
  EXPECT_FALSE((RollingWindowOptions{60.0, 30.0, 0}).validate(0.05).ok());
  EXPECT_TRUE(RollingWindowOptions{}.validate(0.05).ok());
}

}  // namespace
}  // namespace tessera
