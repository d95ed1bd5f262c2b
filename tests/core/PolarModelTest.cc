#include "core/PolarModel.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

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

TEST(PolarModel, ExtentIsCachedAndForgottenOnWrite) {
  PolarModel m(Sick(), {0.0, 0.05, 100});
  m.at(10, 39) = 2.0f;
  EXPECT_EQ(m.extent(10), 40);
  m.at(10, 70) = 1.0f;  // at() forgets the cached extent
  EXPECT_EQ(m.extent(10), 71);
  m.at(10, 70) = 0.0f;
  m.at(10, 39) = 0.0f;
  EXPECT_EQ(m.extent(10), 0);
  EXPECT_FALSE(m.extentsCached());  // the other beams were never asked
  for (int b = 0; b < 361; ++b) m.extent(b);
  EXPECT_TRUE(m.extentsCached());
  float* v = m.beam(10);  // so does beam()
  EXPECT_FALSE(m.extentsCached());
  v[99] = -3.0f;
  EXPECT_EQ(m.extent(10), 100);
  EXPECT_NEAR(m.informativeRange(), 100 * 0.05, 1e-12);
  v = m.beam(10);
  v[99] = -0.0f;  // -0 carries no information
  EXPECT_EQ(m.extent(10), 0);
  EXPECT_EQ(m.informativeRange(), 0.0);
}

TEST(PolarModel, CopiesKeepTheirOwnExtents) {
  PolarModel a(Sick(), {0.0, 0.05, 100});
  a.at(5, 20) = 1.0f;
  EXPECT_EQ(a.extent(5), 21);  // cached in a
  PolarModel b = a;
  EXPECT_EQ(b.extent(5), 21);
  b.at(5, 60) = 1.0f;
  EXPECT_EQ(b.extent(5), 61);
  EXPECT_EQ(a.extent(5), 21);  // a is unchanged
  a = b;
  EXPECT_EQ(a.extent(5), 61);
  PolarModel c = std::move(b);
  EXPECT_EQ(c.extent(5), 61);
}

TEST(PolarModel, ExtentsOfAConstModelAgreeAcrossThreads) {
  PolarModel m(Sick(), {0.0, 0.05, 1000});
  for (int b = 0; b < 361; ++b) m.at(b, (b * 37) % 1000) = 1.0f;
  const PolarModel& cm = m;
  std::vector<std::vector<int>> seen(4, std::vector<int>(361));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int b = 0; b < 361; ++b) seen[t][b] = cm.extent((b + 90 * t) % 361);
    });
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < 4; ++t)
    for (int b = 0; b < 361; ++b) ASSERT_EQ(seen[t][b], (((b + 90 * t) % 361) * 37) % 1000 + 1) << t << " " << b;
}

TEST(PolarModel, CountInformativeCellsSkipsTrailingZeros) {
  std::vector<float> v(100, 0.0f);
  EXPECT_EQ(CountInformativeCells(v.data(), 100), 0);
  v[3] = 1.0f;
  EXPECT_EQ(CountInformativeCells(v.data(), 100), 4);
  v[47] = -0.0f;
  EXPECT_EQ(CountInformativeCells(v.data(), 100), 4);
  v[47] = -2.0f;
  EXPECT_EQ(CountInformativeCells(v.data(), 100), 48);
  EXPECT_EQ(CountInformativeCells(v.data(), 40), 4);  // only the first n count
  v[99] = 1e-30f;
  EXPECT_EQ(CountInformativeCells(v.data(), 100), 100);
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
