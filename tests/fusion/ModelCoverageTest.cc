// fusion/ModelCoverage.h against the GPU's own box filter: every cell a model changes
// when drawn over the whole grid (GlWarp::accumulate, a full-screen triangle) has its
// centre inside the model's coverage triangles, for scans, a full-turn scanner, a
// one-beam sonar, beams that end short beside long ones and poses from a fixed seed.
// The point-in-triangle test counts a centre on an edge as inside (the rasterizer then
// gives it to exactly one of the two triangles sharing the edge).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "fusion/GlWarp.h"
#include "fusion/ModelCoverage.h"
#include "support/GlSuiteContext.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

bool InTriangle(double px, double py, const float* t) {
  auto cross = [&](int a, int b) {
    return (t[2 * b] - t[2 * a]) * (py - t[2 * a + 1]) - (t[2 * b + 1] - t[2 * a + 1]) * (px - t[2 * a]);
  };
  const double c0 = cross(0, 1), c1 = cross(1, 2), c2 = cross(2, 0);
  return (c0 >= 0 && c1 >= 0 && c2 >= 0) || (c0 <= 0 && c1 <= 0 && c2 <= 0);
}

class ModelCoverageTest : public testing_gl::GlSuiteContext {};

TEST_F(ModelCoverageTest, HoldsEveryCellTheBoxFilterChanges) {
  const PolarModel full = testing::FullTurnScanner(), sonar = testing::OneBeamSonar();
  // Short beams beside long ones: every fifth beam to 9 m, the others to 1 m.
  PolarModel spikes({-1.0, 0.01, 201, 0.01}, {0.1, 0.05, 180});
  for (int b = 0; b < 201; ++b)
    for (int i = 0; i < (b % 5 == 0 ? 180 : 18); ++i) spikes.at(b, i) = -1.0f;
  const PolarModel scan = testing::SyntheticScan();
  const PolarModel* kinds[] = {&scan, &full, &sonar, &spikes};
  std::mt19937 rng(20261225);  // fixed: the poses are the same every run
  std::uniform_real_distribution<double> xy(-6.0, 6.0), yaw(-M_PI, M_PI);
  GlWarpOptions o;
  auto warp = GlWarp::Create(context(), o);
  ASSERT_TRUE(warp.ok()) << warp.error().ToString();
  const CellBounds region{-300, -300, 300, 300};
  const double cell_m = 0.05;
  ASSERT_TRUE((*warp)->setGrid(region, cell_m).ok());
  GridPatch out;
  out.reset(region, cell_m);
  int64_t changed_total = 0, missed_total = 0, covered_total = 0;
  for (int k = 0; k < 16; ++k) {
    const PolarModel& model = *kinds[k % 4];
    const Pose2 pose{xy(rng), xy(rng), yaw(rng)};
    ASSERT_TRUE((*warp)->clearGrid().ok());
    ASSERT_TRUE((*warp)->accumulate(model, pose).ok());
    ASSERT_TRUE((*warp)->readBack(out).ok());
    std::vector<float> tri;
    const int64_t vertices = AppendModelCoverage(model, pose, region.min_x, region.min_y, cell_m, tri);
    ASSERT_EQ(static_cast<size_t>(vertices) * 2, tri.size());
    int64_t missed = 0, changed = 0;
    std::vector<char> inside(out.values.size(), 0);
    for (int64_t t = 0; t < vertices / 3; ++t) {
      const float* v = tri.data() + 6 * t;
      const double x0 = std::min({v[0], v[2], v[4]}), x1 = std::max({v[0], v[2], v[4]});
      const double y0 = std::min({v[1], v[3], v[5]}), y1 = std::max({v[1], v[3], v[5]});
      for (int64_t iy = std::max<int64_t>(0, static_cast<int64_t>(std::floor(y0 - 0.5)));
           iy <= std::min<int64_t>(out.height() - 1, static_cast<int64_t>(std::ceil(y1))); ++iy)
        for (int64_t ix = std::max<int64_t>(0, static_cast<int64_t>(std::floor(x0 - 0.5)));
             ix <= std::min<int64_t>(out.width() - 1, static_cast<int64_t>(std::ceil(x1))); ++ix)
          if (InTriangle(ix + 0.5, iy + 0.5, v)) inside[static_cast<size_t>(iy * out.width() + ix)] = 1;
    }
    for (size_t c = 0; c < out.values.size(); ++c) {
      if (out.values[c] == 0.0f) continue;
      ++changed;
      if (!inside[c]) {
        if (missed < 3)
          std::printf("model %d: cell %lld,%lld value %g outside the coverage (sensor at %.2f,%.2f)\n", k,
                      static_cast<long long>(static_cast<int64_t>(c) % out.width() + region.min_x),
                      static_cast<long long>(static_cast<int64_t>(c) / out.width() + region.min_y), out.values[c],
                      pose.x_m / cell_m, pose.y_m / cell_m);
        ++missed;
      }
    }
    for (char c : inside) covered_total += c;
    changed_total += changed;
    missed_total += missed;
    EXPECT_EQ(missed, 0) << "model " << k;
  }
  std::printf("%lld cells changed by 16 models, all inside %lld covered cells; %lld missed\n",
              static_cast<long long>(changed_total), static_cast<long long>(covered_total),
              static_cast<long long>(missed_total));
  EXPECT_GT(changed_total, 100000);
}

}  // namespace
}  // namespace tessera
