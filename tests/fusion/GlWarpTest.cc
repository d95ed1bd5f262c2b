#include "fusion/GlWarp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "fusion/EglContext.h"
#include "fusion/ExactOverlayWarp.h"
#include "fusion/SamplingWarp.h"
#include "support/GlSuiteContext.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using testing::Compare;
using testing::Diff;
using testing::Patch;
using testing::SyntheticScan;
using testing::Wedge;

// One context for the suite (support/GlSuiteContext.h).
class GlWarpTest : public testing_gl::GlSuiteContext {
 protected:
  std::unique_ptr<GlWarp> Make(GlFilter filter, int max_tile_cells = 4096, float max_anisotropy = 16.0f) {
    GlWarpOptions o;
    o.filter = filter;
    o.max_tile_cells = max_tile_cells;
    o.max_anisotropy = max_anisotropy;
    auto w = GlWarp::Create(context(), o);
    EXPECT_TRUE(w.ok()) << (w.ok() ? "" : w.error().ToString());
    return w.ok() ? std::move(*w) : nullptr;
  }
};

TEST_F(GlWarpTest, ContextReportsItsRenderer) {
  const EglDeviceInfo& info = context().info();
  EXPECT_FALSE(info.gl_renderer.empty());
  EXPECT_FALSE(info.gl_version.empty());
  EXPECT_NE(context().description().find(info.gl_renderer), std::string::npos);
  RecordProperty("gl_device", context().description());
  std::printf("GL: %s\n", context().description().c_str());
  // Where the hardware-first choice fell back to software, asking for software only
  // must find the same renderer (here: llvmpipe).
  if (info.software) {
    EglContextOptions o;
    o.device = EglDevicePreference::kSoftwareOnly;
    auto soft = EglContext::Create(o);
    ASSERT_TRUE(soft.ok()) << soft.error().ToString();
    EXPECT_TRUE((*soft)->info().software);
    EXPECT_EQ((*soft)->info().gl_renderer, info.gl_renderer);
    ASSERT_TRUE(context().makeCurrent().ok());  // Create made the new one current
  }
}

TEST_F(GlWarpTest, RejectsBadOptions) {
  GlWarpOptions o;
  o.max_anisotropy = 0.5f;
  auto w = GlWarp::Create(context(), o);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.error().kind, ErrorKind::kInvalidArgument);
  EglContextOptions c;
  c.gl_major = 2;
  EXPECT_EQ(EglContext::Create(c).error().kind, ErrorKind::kInvalidArgument);
}

TEST_F(GlWarpTest, UniformWedgeAndExactZerosOutside) {
  for (GlFilter filter : {GlFilter::kBox, GlFilter::kTexture}) {
    auto warp = Make(filter);
    ASSERT_NE(warp, nullptr);
    GridPatch p = Patch(-20, -20, 20, 20, 0.5);
    // 91 beams of 1° over ±45°: the texture filter's bilinear tent blurs one beam at
    // the edges of the field of view, so the wedge has many narrow ones.
    PolarModel m({-M_PI / 4, M_PI / 180, 91, M_PI / 180}, {0.0, 0.5, 20});
    for (int b = 0; b < 91; ++b)
      for (int i = 0; i < 20; ++i) m.at(b, i) = 2.0f;
    ASSERT_TRUE(warp->warp(m, Pose2{}, p).ok());
    // Inside one uniform region both filters return the value (float shader maths).
    EXPECT_NEAR(p.at(6, 0), 2.0f, 1e-5);
    EXPECT_NEAR(p.at(10, 3), 2.0f, 1e-5);
    // Behind the sensor, outside the ±45° footprint and beyond 10 m: exactly 0.
    EXPECT_EQ(p.at(-6, 0), 0.0f);
    EXPECT_EQ(p.at(1, 8), 0.0f);
    EXPECT_EQ(p.at(19, 19), 0.0f);
    EXPECT_EQ(p.at(-20, -20), 0.0f);
  }
}

TEST_F(GlWarpTest, BoxFilterTakesAreaFractionsOfHandMadeModels) {
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  // Radial cells of 1 m with 0, 0, 1, 3: cell [3, 4] x [0, 1] seen from (0.5, 0.5) is
  // centred at rho = 3, its box [2.5, 3.5] takes half of each (see CpuWarpTest).
  PolarModel radial({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 4});
  radial.at(0, 2) = 1.0f, radial.at(0, 3) = 3.0f;
  GridPatch p = Patch(0, -4, 6, 5, 1.0);
  ASSERT_TRUE(warp->warp(radial, Pose2{0.5, 0.5, 0.0}, p).ok());
  EXPECT_NEAR(p.at(3, 0), 2.0f, 1e-5);
  // Two beams of 90° (4 below the x axis, 8 above): a cell centred on the boundary
  // ray takes half of each; one wholly inside a beam takes its value.
  PolarModel two({-M_PI / 4, M_PI / 2, 2, M_PI / 2}, {0.0, 1.0, 10});
  for (int i = 0; i < 10; ++i) two.at(0, i) = 4.0f, two.at(1, i) = 8.0f;
  GridPatch q = Patch(-10, -10, 10, 10, 0.5);
  ASSERT_TRUE(warp->warp(two, Pose2{0.0, 0.25, 0.0}, q).ok());
  EXPECT_NEAR(q.at(8, 0), 6.0f, 1e-4);
  EXPECT_NEAR(q.at(8, 2), 8.0f, 1e-5);
  EXPECT_NEAR(q.at(8, -2), 4.0f, 1e-5);
}

TEST_F(GlWarpTest, TextureFilterInterpolatesBilinearly) {
  // eq. 24-25. Radial cells of 1 m with values 1..8 on a 0.25 m grid, sensor at
  // (0, 0.125): cell (12, 0) = [3, 3.25] x [0, 0.25] is centred at rho = 3.125 on the
  // beam axis, between the texel centres 2.5 (value 3) and 3.5 (value 4) with weight
  // 0.625 on the second: 3.625. Magnified (a cell moves 1/4 texel), so level 0 alone.
  // Without anisotropic filtering: llvmpipe's samples along the major axis even when
  // magnifying (3.616 here).
  auto warp = Make(GlFilter::kTexture, 4096, 1.0f);
  ASSERT_NE(warp, nullptr);
  PolarModel m({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 8});
  for (int i = 0; i < 8; ++i) m.at(0, i) = static_cast<float>(i + 1);
  GridPatch p = Patch(0, -4, 40, 4, 0.25);
  ASSERT_TRUE(warp->warp(m, Pose2{0.0, 0.125, 0.0}, p).ok());
  // GPU filtering weights are fixed point (8 bits on most hardware): 1/256 of the step.
  EXPECT_NEAR(p.at(12, 0), 3.625f, 1.0 / 256 + 1e-5);
}

// The synthetic 361-beam scan at poses with non-axis yaws and negative coordinates.
TEST_F(GlWarpTest, SyntheticScanAgainstSamplingAndExact) {
  // Box filter: CpuWarp's mathematics in float, as close to the exact overlay as
  // CpuWarp. Texture filter (the paper's method): the bilinear tent spreads each hit
  // cell (l_occ = 16.97 next to l_emp = -5.46) over two texels in both directions;
  // Table I reports 0.15 / 18. docs/gpu.md gives the measured errors of both.
  struct Case {
    GlFilter filter;
    double exact_mean, exact_max, sampling_mean;
  };
  const PolarModel m = SyntheticScan();
  for (const Pose2& pose : {Pose2{-12.34, -4.71, 0.7}, Pose2{3.21, -8.8, -1.082}}) {
    // 20 m x 20 m centred on the sensor holds the whole room at any yaw (the draw is
    // scissored to the sector's bounding box, which must follow the yaw).
    const int64_t cx = static_cast<int64_t>(std::floor(pose.x_m / 0.05));
    const int64_t cy = static_cast<int64_t>(std::floor(pose.y_m / 0.05));
    GridPatch exact = Patch(cx - 200, cy - 200, cx + 200, cy + 200, 0.05), sampling = exact;
    ASSERT_TRUE(ExactOverlayWarp().warp(m, pose, exact).ok());
    ASSERT_TRUE(SamplingWarp().warp(m, pose, sampling).ok());
    for (const Case& c : {Case{GlFilter::kBox, 0.05, 5.0, 0.05}, Case{GlFilter::kTexture, 0.1, 20.0, 0.1}}) {
      auto warp = Make(c.filter);
      ASSERT_NE(warp, nullptr);
      GridPatch gl = exact;
      ASSERT_TRUE(warp->warp(m, pose, gl).ok());
      const Diff to_exact = Compare(gl, exact), to_sampling = Compare(gl, sampling);
      std::printf("%s, yaw %.3f: vs exact mean %.4f max %.2f; vs sampling mean %.4f max %.2f\n",
                  c.filter == GlFilter::kBox ? "box" : "texture", pose.yaw_rad, to_exact.mean, to_exact.max,
                  to_sampling.mean, to_sampling.max);
      EXPECT_LE(to_exact.mean, c.exact_mean);
      EXPECT_LE(to_exact.max, c.exact_max);
      EXPECT_LE(to_sampling.mean, c.sampling_mean);
      // Behind the sensor: exactly 0.
      const Eigen::Vector2d behind = pose * Eigen::Vector2d(-3.0, 0.4);
      EXPECT_EQ(gl.at(static_cast<int64_t>(std::floor(behind.x() / 0.05)),
                      static_cast<int64_t>(std::floor(behind.y() / 0.05))),
                0.0f);
    }
  }
}

TEST_F(GlWarpTest, EveryCellOutsideTheFieldOfViewIsExactlyZero) {
  const PolarModel m = SyntheticScan();
  const Pose2 pose{5.5, -2.25, -2.4};
  for (GlFilter filter : {GlFilter::kBox, GlFilter::kTexture}) {
    auto warp = Make(filter);
    ASSERT_NE(warp, nullptr);
    GridPatch p;
    p.reset(ModelFootprint(m, pose, 0.05), 0.05);
    ASSERT_TRUE(warp->warp(m, pose, p).ok());
    int checked = 0;
    const Pose2 T_sensor_world = pose.inverse();
    for (int64_t iy = p.region.min_y; iy < p.region.max_y; ++iy) {
      for (int64_t ix = p.region.min_x; ix < p.region.max_x; ++ix) {
        const Eigen::Vector2d c = T_sensor_world * Eigen::Vector2d((ix + 0.5) * 0.05, (iy + 0.5) * 0.05);
        // The field of view spans ±90.25° (beam centres ±90° plus half a beam): a cell
        // whose centre is further from it than half a diagonal can subtend cannot meet it.
        const double rho = c.norm(), reach = 0.05 * M_SQRT2 / 2;
        const double beyond = std::abs(std::atan2(c.y(), c.x())) - (M_PI / 2 + M_PI / 720);
        if (rho > reach && beyond > std::asin(std::min(1.0, reach / rho)) + 1e-5) {
          ASSERT_EQ(p.at(ix, iy), 0.0f) << "cell (" << ix << ", " << iy << ")";
          ++checked;
        }
      }
    }
    EXPECT_GT(checked, 1000);
  }
}

TEST_F(GlWarpTest, TilesJoinSeamlessly) {
  // Framebuffers of 64 cells: the patch is drawn in tiles whose results must match the
  // one-tile draw (the tile origin moves the float positions by rounding only).
  const PolarModel m = SyntheticScan();
  const Pose2 pose{1.0, 2.0, 0.3};
  auto whole = Make(GlFilter::kBox);
  auto tiled = Make(GlFilter::kBox, 64);
  ASSERT_NE(whole, nullptr);
  ASSERT_NE(tiled, nullptr);
  GridPatch a, b;
  a.reset(ModelFootprint(m, pose, 0.05), 0.05);
  b.reset(a.region, 0.05);
  ASSERT_TRUE(whole->warp(m, pose, a).ok());
  ASSERT_TRUE(tiled->warp(m, pose, b).ok());
  const Diff d = Compare(a, b);
  EXPECT_LT(d.max, 0.01);  // float rounding of positions moved by up to 20 m
}

TEST_F(GlWarpTest, AccumulatingTwiceIsTwiceOnce) {
  // Additive blending of negative and positive floats on the persistent grid: twice the
  // same model is exactly twice its values (x + x = 2x in floating point), and once is
  // what warp() returns.
  const PolarModel m = SyntheticScan();
  const Pose2 pose{-3.0, 1.5, 1.9};
  for (GlFilter filter : {GlFilter::kBox, GlFilter::kTexture}) {
    auto warp = Make(filter);
    ASSERT_NE(warp, nullptr);
    const CellBounds region = ModelFootprint(m, pose, 0.05);
    GridPatch once, twice, direct;
    once.reset(region, 0.05);
    twice.reset(region, 0.05);
    direct.reset(region, 0.05);
    ASSERT_TRUE(warp->setGrid(region, 0.05).ok());
    ASSERT_TRUE(warp->accumulate(m, pose).ok());
    ASSERT_TRUE(warp->readBack(once).ok());
    ASSERT_TRUE(warp->accumulate(m, pose).ok());
    ASSERT_TRUE(warp->readBack(twice).ok());
    ASSERT_TRUE(warp->warp(m, pose, direct).ok());
    int negative = 0;
    for (size_t i = 0; i < once.values.size(); ++i) {
      ASSERT_EQ(twice.values[i], 2.0f * once.values[i]) << i;
      negative += once.values[i] < 0.0f;
    }
    EXPECT_GT(negative, 10000);  // the free space is negative log-odds
    EXPECT_LT(Compare(once, direct).max, 1e-6);
    ASSERT_TRUE(warp->clearGrid().ok());
    ASSERT_TRUE(warp->readBack(once).ok());
    EXPECT_EQ(*std::max_element(once.values.begin(), once.values.end()), 0.0f);
  }
}

TEST_F(GlWarpTest, AccumulateClipsToTheGridAndReadBackChecksItsRegion) {
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  GridPatch p = Patch(0, 0, 40, 40, 0.5);
  EXPECT_EQ(warp->accumulate(Wedge(1.0f, 10.0, 0.5), Pose2{}).error().kind, ErrorKind::kInvalidArgument);  // no grid yet
  ASSERT_TRUE(warp->setGrid(p.region, 0.5).ok());
  // The sensor at (-5, 10) looking east: only part of its footprint is in the grid.
  ASSERT_TRUE(warp->accumulate(Wedge(1.0f, 10.0, 0.5), Pose2{-5.0, 10.0, 0.0}).ok());
  ASSERT_TRUE(warp->readBack(p).ok());
  EXPECT_NEAR(p.at(2, 20), 1.0f, 1e-5);  // (1.25, 10.25): 6.25 m ahead
  EXPECT_EQ(p.at(20, 20), 0.0f);         // 15 m ahead: beyond the 10 m model
  GridPatch outside = Patch(30, 30, 50, 50, 0.5);
  EXPECT_EQ(warp->readBack(outside).error().kind, ErrorKind::kOutOfRange);
}

// What accumulate() says it may have changed is what a caller reads back to publish:
// every cell it changed lies inside, the bounds lie inside the grid, and a model that
// misses the grid changes nothing and says so.
TEST_F(GlWarpTest, AccumulateReturnsBoundsHoldingEveryCellItChanged) {
  const PolarModel m = SyntheticScan();
  for (GlFilter filter : {GlFilter::kBox, GlFilter::kTexture}) {
    auto warp = Make(filter);
    ASSERT_NE(warp, nullptr);
    GridPatch grid = Patch(-200, -200, 200, 200, 0.05);
    ASSERT_TRUE(warp->setGrid(grid.region, 0.05).ok());
    for (const Pose2& pose : {Pose2{0.0, 0.0, 0.3}, Pose2{-8.0, 6.0, -2.4}, Pose2{9.5, -9.0, 1.2}}) {
      SCOPED_TRACE(pose.yaw_rad);
      ASSERT_TRUE(warp->clearGrid().ok());
      auto changed = warp->accumulate(m, pose);
      ASSERT_TRUE(changed.ok()) << changed.error().ToString();
      ASSERT_FALSE(changed->empty());
      EXPECT_GE(changed->min_x, grid.region.min_x);  // inside the grid
      EXPECT_LE(changed->max_x, grid.region.max_x);
      EXPECT_GE(changed->min_y, grid.region.min_y);
      EXPECT_LE(changed->max_y, grid.region.max_y);
      ASSERT_TRUE(warp->readBack(grid).ok());
      int64_t outside = 0, inside = 0;
      for (int64_t y = grid.region.min_y; y < grid.region.max_y; ++y)
        for (int64_t x = grid.region.min_x; x < grid.region.max_x; ++x) {
          if (grid.at(x, y) == 0.0f) continue;
          const bool in = x >= changed->min_x && x < changed->max_x && y >= changed->min_y && y < changed->max_y;
          (in ? inside : outside) += 1;
        }
      EXPECT_EQ(outside, 0);
      EXPECT_GT(inside, 10000);
    }
    // 50 m east of the grid: nothing touched, nothing to read back.
    auto none = warp->accumulate(m, Pose2{60.0, 0.0, 0.0});
    ASSERT_TRUE(none.ok());
    EXPECT_TRUE(none->empty());
  }
}

// A batch is the models accumulated one by one: 70 models (two draws of at most 64),
// of three geometries (a 361-beam scan, a full-turn scanner, a one-beam sonar), poses
// drawn from a fixed seed, some beyond the grid, one with nothing informative. Box
// filter: the batch's shader repeats the single draw's arithmetic term for term and
// blending adds in draw order (bit for bit on llvmpipe); another GLSL compiler may
// contract or reorder the two shaders differently, hence 1e-5 of the sums' magnitude.
// The texture filter draws a model at a time and agrees exactly.
TEST_F(GlWarpTest, ABatchAddsWhatItsModelsAddOneByOne) {
  const PolarModel full = testing::FullTurnScanner(), sonar = testing::OneBeamSonar();
  const PolarModel empty({-0.5, 0.01, 101, 0.01}, {0.0, 0.05, 50});  // all zero
  const PolarModel scan = SyntheticScan();
  const PolarModel* kinds[] = {&scan, &full, &sonar};
  std::mt19937 rng(20261224);  // fixed: the poses are the same every run
  std::uniform_real_distribution<double> xy(-14.0, 14.0), yaw(-M_PI, M_PI);
  std::vector<GlPosedModel> batch;
  for (int i = 0; i < 70; ++i) batch.push_back({kinds[i % 3], Pose2{xy(rng), xy(rng), yaw(rng)}});
  batch[17] = {&empty, Pose2{1.0, 1.0, 0.0}};
  for (GlFilter filter : {GlFilter::kBox, GlFilter::kTexture}) {
    SCOPED_TRACE(filter == GlFilter::kBox ? "box" : "texture");
    auto warp = Make(filter);
    ASSERT_NE(warp, nullptr);
    const CellBounds region{-200, -200, 200, 200};
    GridPatch one_by_one, batched;
    one_by_one.reset(region, 0.05);
    batched.reset(region, 0.05);
    ASSERT_TRUE(warp->setGrid(region, 0.05).ok());
    std::vector<CellBounds> expected_bounds;
    for (const GlPosedModel& m : batch) {
      auto c = warp->accumulate(*m.model, m.T_world_sensor);
      ASSERT_TRUE(c.ok()) << c.error().ToString();
      expected_bounds.push_back(*c);
    }
    ASSERT_TRUE(warp->readBack(one_by_one).ok());
    ASSERT_TRUE(warp->clearGrid().ok());
    auto bounds = warp->accumulateBatch(batch);
    ASSERT_TRUE(bounds.ok()) << bounds.error().ToString();
    ASSERT_TRUE(warp->readBack(batched).ok());
    ASSERT_EQ(bounds->size(), batch.size());
    int outside_grid = 0;
    for (size_t i = 0; i < batch.size(); ++i) {
      EXPECT_EQ((*bounds)[i].min_x, expected_bounds[i].min_x) << i;
      EXPECT_EQ((*bounds)[i].max_y, expected_bounds[i].max_y) << i;
      outside_grid += (*bounds)[i].empty();
    }
    EXPECT_TRUE((*bounds)[17].empty());
    EXPECT_GE(outside_grid, 1);
    double worst = 0.0, magnitude = 0.0;
    int64_t nonzero = 0;
    for (size_t k = 0; k < batched.values.size(); ++k) {
      worst = std::max(worst, std::abs(static_cast<double>(batched.values[k]) - one_by_one.values[k]));
      magnitude = std::max(magnitude, std::abs(static_cast<double>(one_by_one.values[k])));
      nonzero += one_by_one.values[k] != 0.0f;
    }
    EXPECT_GT(nonzero, 50000);
    EXPECT_LE(worst, filter == GlFilter::kBox ? 1e-5 * magnitude : 0.0) << "magnitude " << magnitude;
  }
}

// The read-back without a stall copies what the grid held when it started: a model
// drawn after the start is not in it, and the next read-back has it. Its regions come
// back in order and equal what readBack() gives; misuse is refused.
TEST_F(GlWarpTest, AStartedReadBackHoldsTheGridAsItWasAtTheStart) {
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  const PolarModel scan = SyntheticScan();
  const CellBounds grid{-200, -200, 200, 200};
  EXPECT_EQ(warp->startReadBack(std::vector<CellBounds>{}).error().kind, ErrorKind::kInvalidArgument);  // no grid
  ASSERT_TRUE(warp->setGrid(grid, 0.05).ok());
  EXPECT_EQ(warp->finishReadBack().error().kind, ErrorKind::kInvalidArgument);  // none pending
  ASSERT_TRUE(warp->accumulate(scan, Pose2{0.0, 0.0, 0.4}).ok());
  const std::vector<CellBounds> regions = {{-64, -64, 0, 0}, {0, 0, 64, 64}, {}, {100, -200, 200, -100}, {-200, 0, -1, 190}};
  std::vector<GridPatch> expected(regions.size());
  for (size_t i = 0; i < regions.size(); ++i) {
    expected[i].reset(regions[i], 0.05);
    ASSERT_TRUE(warp->readBack(expected[i]).ok());
  }
  ASSERT_TRUE(warp->startReadBack(regions).ok());
  EXPECT_TRUE(warp->readBackPending());
  EXPECT_EQ(warp->startReadBack(regions).error().kind, ErrorKind::kInvalidArgument);  // one at a time
  ASSERT_TRUE(warp->accumulate(scan, Pose2{1.0, -2.0, 2.0}).ok());  // after the start
  auto got = warp->finishReadBack();
  ASSERT_TRUE(got.ok()) << got.error().ToString();
  EXPECT_FALSE(warp->readBackPending());
  ASSERT_EQ(got->size(), regions.size());
  int64_t nonzero = 0;
  for (size_t i = 0; i < regions.size(); ++i) {
    EXPECT_EQ((*got)[i].region.min_x, regions[i].min_x);
    ASSERT_EQ((*got)[i].values.size(), expected[i].values.size());
    for (size_t k = 0; k < expected[i].values.size(); ++k) {
      ASSERT_EQ((*got)[i].values[k], expected[i].values[k]) << i << " " << k;
      nonzero += expected[i].values[k] != 0.0f;
    }
  }
  EXPECT_GT(nonzero, 1000);
  // The next read-back has the second model.
  ASSERT_TRUE(warp->startReadBack(std::vector<CellBounds>{grid}).ok());
  auto both = warp->finishReadBack();
  ASSERT_TRUE(both.ok());
  GridPatch now;
  now.reset(grid, 0.05);
  ASSERT_TRUE(warp->readBack(now).ok());
  EXPECT_EQ((*both)[0].values, now.values);
  EXPECT_EQ(warp->startReadBack(std::vector<CellBounds>{{190, 190, 210, 210}}).error().kind, ErrorKind::kOutOfRange);
  // clearGrid drops a pending read-back.
  ASSERT_TRUE(warp->startReadBack(std::vector<CellBounds>{grid}).ok());
  ASSERT_TRUE(warp->clearGrid().ok());
  EXPECT_FALSE(warp->readBackPending());
}

// moveGrid: the cells of both regions keep their values bit for bit, the others are 0,
// and later models land at their new place; a region of another size is refused.
TEST_F(GlWarpTest, AMovedGridKeepsTheOverlapAndZeroesTheRest) {
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  const PolarModel scan = SyntheticScan();
  const CellBounds first{-256, -256, 256, 256};
  EXPECT_EQ(warp->moveGrid(first).error().kind, ErrorKind::kInvalidArgument);  // no grid yet
  ASSERT_TRUE(warp->setGrid(first, 0.05).ok());
  ASSERT_TRUE(warp->accumulate(scan, Pose2{0.0, 0.0, 0.4}).ok());
  ASSERT_TRUE(warp->accumulate(scan, Pose2{1.0, -2.0, 2.0}).ok());
  GridPatch before;
  before.reset(first, 0.05);
  ASSERT_TRUE(warp->readBack(before).ok());
  EXPECT_EQ(warp->moveGrid({0, 0, 100, 100}).error().kind, ErrorKind::kInvalidArgument);  // another size
  const CellBounds second{-64, -320, 448, 192};  // 192 cells east, 64 south
  for (int step = 0; step < 2; ++step) {  // the second move reuses the spare texture
    const CellBounds to = step == 0 ? second : first;
    const CellBounds from = step == 0 ? first : second;
    ASSERT_TRUE(warp->moveGrid(to).ok());
    EXPECT_EQ(warp->gridRegion().min_x, to.min_x);
    GridPatch after;
    after.reset(to, 0.05);
    ASSERT_TRUE(warp->readBack(after).ok());
    const CellBounds both = Intersect(first, second);
    int64_t kept_nonzero = 0;
    for (int64_t iy = to.min_y; iy < to.max_y; ++iy)
      for (int64_t ix = to.min_x; ix < to.max_x; ++ix) {
        const bool in_both = ix >= both.min_x && ix < both.max_x && iy >= both.min_y && iy < both.max_y;
        const float want = in_both ? before.at(ix, iy) : 0.0f;
        ASSERT_EQ(after.at(ix, iy), want) << "step " << step << " cell " << ix << "," << iy;
        kept_nonzero += in_both && want != 0.0f;
      }
    EXPECT_GT(kept_nonzero, 1000) << "from " << from.min_x;
    before.reset(to, 0.05);
    ASSERT_TRUE(warp->readBack(before).ok());
  }
  // A model after the move lands where a fresh grid of that region puts it.
  ASSERT_TRUE(warp->clearGrid().ok());
  ASSERT_TRUE(warp->moveGrid(second).ok());
  ASSERT_TRUE(warp->accumulate(scan, Pose2{3.0, -1.0, -0.7}).ok());
  GridPatch moved, fresh;
  moved.reset(second, 0.05);
  ASSERT_TRUE(warp->readBack(moved).ok());
  auto other = Make(GlFilter::kBox);
  ASSERT_NE(other, nullptr);
  ASSERT_TRUE(other->setGrid(second, 0.05).ok());
  ASSERT_TRUE(other->accumulate(scan, Pose2{3.0, -1.0, -0.7}).ok());
  fresh.reset(second, 0.05);
  ASSERT_TRUE(other->readBack(fresh).ok());
  EXPECT_EQ(moved.values, fresh.values);
}

// GlGridClamp::kPerModel: the grid kept on the GPU is clamped after every model, as the
// CPU's WorldGrid::addRuns does: each model's own values (read back alone from a grid
// that clamps nothing) added on the host one by one with std::clamp give the same grid.
// Models of +-5 and a scan, at poses where they overlap, so that cells reach the clamp
// and come back (+7, then -5: 2, not the 7 + 5 - 5 of a clamp at the end). One at a
// time the GPU's arithmetic is the host's (a float add, then min and max), so the grids
// are equal bit for bit; in a batch, within the batch's own bound (1e-5 of the clamp).
TEST_F(GlWarpTest, PerModelClampIsTheCpuGridsClampAfterEveryModel) {
  const PolarModel scan = SyntheticScan();
  const PolarModel up = Wedge(5.0f, 8.0, 1.0), down = Wedge(-5.0f, 8.0, 1.0);
  const std::vector<GlPosedModel> models = {
      {&up, Pose2{0.0, 0.0, 0.1}},   {&up, Pose2{0.2, 0.1, 0.0}},  {&down, Pose2{0.1, 0.0, 0.05}},
      {&scan, Pose2{-1.0, 0.5, 0.3}}, {&up, Pose2{0.0, 0.2, 0.2}},  {&down, Pose2{0.3, -0.1, 0.1}},
      {&down, Pose2{0.0, 0.0, 0.0}}, {&scan, Pose2{1.0, -0.5, 2.0}}, {&down, Pose2{0.2, 0.2, 0.15}}};
  const CellBounds region{-200, -200, 200, 200};
  constexpr float kClamp = 7.0f;
  // The host's reference.
  auto plain = Make(GlFilter::kBox);
  ASSERT_NE(plain, nullptr);
  ASSERT_TRUE(plain->setGrid(region, 0.05).ok());
  std::vector<float> reference(static_cast<size_t>(400 * 400), 0.0f);
  GridPatch alone;
  alone.reset(region, 0.05);
  for (const GlPosedModel& m : models) {
    ASSERT_TRUE(plain->clearGrid().ok());
    ASSERT_TRUE(plain->accumulate(*m.model, m.T_world_sensor).ok());
    ASSERT_TRUE(plain->readBack(alone).ok());
    for (size_t k = 0; k < reference.size(); ++k) reference[k] = std::clamp(reference[k] + alone.values[k], -kClamp, kClamp);
  }
  const auto at_clamp = std::count_if(reference.begin(), reference.end(), [](float v) { return std::abs(v) == kClamp; });
  EXPECT_GT(at_clamp, 1000);
  // A cell that went to +7 and then took -5 in the overlap of the first models.
  EXPECT_GT(std::count_if(reference.begin(), reference.end(), [](float v) { return std::abs(v - 2.0f) < 0.01f; }), 100);

  GlWarpOptions o;
  o.grid_clamp = GlGridClamp::kPerModel;
  o.clamp_log_odds = kClamp;
  auto clamped = GlWarp::Create(context(), o);
  ASSERT_TRUE(clamped.ok()) << clamped.error().ToString();
  ASSERT_TRUE((*clamped)->setGrid(region, 0.05).ok());
  for (const GlPosedModel& m : models) ASSERT_TRUE((*clamped)->accumulate(*m.model, m.T_world_sensor).ok());
  GridPatch one_by_one;
  one_by_one.reset(region, 0.05);
  ASSERT_TRUE((*clamped)->readBack(one_by_one).ok());
  EXPECT_EQ(one_by_one.values, reference);

  ASSERT_TRUE((*clamped)->clearGrid().ok());
  ASSERT_TRUE((*clamped)->accumulateBatch(models).ok());
  GridPatch batched;
  batched.reset(region, 0.05);
  ASSERT_TRUE((*clamped)->readBack(batched).ok());
  double worst = 0.0;
  for (size_t k = 0; k < reference.size(); ++k)
    worst = std::max(worst, std::abs(static_cast<double>(batched.values[k]) - reference[k]));
  EXPECT_LE(worst, 1e-5 * kClamp);

  GlWarpOptions bad = o;
  bad.clamp_log_odds = std::nanf("");
  EXPECT_EQ(GlWarp::Create(context(), bad).error().kind, ErrorKind::kInvalidArgument);
}

// A batch with one bad model is refused whole: nothing of it reaches the grid.
// The two kernels of a batch clamped after every model: three draws a model (blending)
// against one dispatch (each cell loaded once, every model added and clamped in order,
// stored once). They compute a model's value in the same GLSL, term for term, and clamp
// alike; only the compilers of the two stages may contract differently, so they are held
// to the batch's bound above (1e-5 of the clamp). Two batches in a row, the second over
// what the first stored. Skipped, with the reason, where the context has no GL 4.3.
TEST_F(GlWarpTest, TheComputeBatchKernelGivesTheFragmentKernelsGrid) {
  const PolarModel scan = SyntheticScan();
  const PolarModel up = Wedge(5.0f, 8.0, 1.0), down = Wedge(-5.0f, 8.0, 1.0);
  const std::vector<GlPosedModel> first = {
      {&up, Pose2{0.0, 0.0, 0.1}},   {&up, Pose2{0.2, 0.1, 0.0}},  {&down, Pose2{0.1, 0.0, 0.05}},
      {&scan, Pose2{-1.0, 0.5, 0.3}}, {&up, Pose2{0.0, 0.2, 0.2}}};
  const std::vector<GlPosedModel> second = {
      {&down, Pose2{0.3, -0.1, 0.1}}, {&down, Pose2{0.0, 0.0, 0.0}}, {&scan, Pose2{1.0, -0.5, 2.0}},
      {&down, Pose2{0.2, 0.2, 0.15}}, {&scan, Pose2{6.0, 4.0, -2.5}}};
  const CellBounds region{-200, -200, 200, 200};
  constexpr float kClamp = 7.0f;
  std::vector<std::vector<float>> grids;
  for (GlBatchKernel kernel : {GlBatchKernel::kFragment, GlBatchKernel::kCompute}) {
    GlWarpOptions o;
    o.grid_clamp = GlGridClamp::kPerModel;
    o.clamp_log_odds = kClamp;
    o.batch_kernel = kernel;
    auto w = GlWarp::Create(context(), o);
    if (!w && kernel == GlBatchKernel::kCompute) GTEST_SKIP() << w.error().ToString();
    ASSERT_TRUE(w.ok()) << w.error().ToString();
    EXPECT_EQ((*w)->batchKernel(), kernel);
    ASSERT_TRUE((*w)->setGrid(region, 0.05).ok());
    auto a = (*w)->accumulateBatch(first);
    ASSERT_TRUE(a.ok()) << a.error().ToString();
    auto b = (*w)->accumulateBatch(second);
    ASSERT_TRUE(b.ok()) << b.error().ToString();
    GridPatch out;
    out.reset(region, 0.05);
    ASSERT_TRUE((*w)->readBack(out).ok());
    grids.push_back(out.values);
  }
  ASSERT_EQ(grids.size(), 2u);
  // kAuto: the dispatch on a GPU, the draws on Mesa's software renderer (slower there).
  GlWarpOptions automatic;
  automatic.grid_clamp = GlGridClamp::kPerModel;
  auto chosen = GlWarp::Create(context(), automatic);
  ASSERT_TRUE(chosen.ok());
  if (context().info().software) {
    EXPECT_EQ((*chosen)->batchKernel(), GlBatchKernel::kFragment);
  }
  double worst = 0.0;
  size_t differ = 0, nonzero = 0, clamped = 0;
  for (size_t k = 0; k < grids[0].size(); ++k) {
    const double d = std::abs(static_cast<double>(grids[1][k]) - grids[0][k]);
    worst = std::max(worst, d);
    differ += d > 0.0;
    nonzero += grids[0][k] != 0.0f;
    clamped += std::abs(grids[0][k]) == kClamp;
  }
  std::printf("compute vs fragment kernel: %zu of %zu non-zero cells differ, at most %.3g; %zu at the clamp\n", differ,
              nonzero, worst, clamped);
  EXPECT_GT(nonzero, 10000u);
  EXPECT_GT(clamped, 1000u);
  EXPECT_LE(worst, 1e-5 * kClamp);
}

TEST_F(GlWarpTest, ARefusedBatchLeavesTheGridAsItWas) {
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  const PolarModel scan = SyntheticScan();
  GridPatch grid = Patch(-200, -200, 200, 200, 0.05);
  ASSERT_TRUE(warp->setGrid(grid.region, 0.05).ok());
  const std::vector<GlPosedModel> batch = {{&scan, Pose2{}}, {&scan, Pose2{std::nan(""), 0.0, 0.0}}};
  auto refused = warp->accumulateBatch(batch);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().kind, ErrorKind::kInvalidArgument);
  const std::vector<GlPosedModel> none = {{nullptr, Pose2{}}};
  EXPECT_EQ(warp->accumulateBatch(none).error().kind, ErrorKind::kInvalidArgument);
  ASSERT_TRUE(warp->readBack(grid).ok());
  EXPECT_EQ(*std::max_element(grid.values.begin(), grid.values.end()), 0.0f);
  EXPECT_EQ(*std::min_element(grid.values.begin(), grid.values.end()), 0.0f);
}

TEST_F(GlWarpTest, FullTurnScannerWrapsAround) {
  PolarModel m({-M_PI, M_PI / 180, 360, M_PI / 180}, {0.0, 0.05, 100});
  for (int b = 0; b < 360; ++b)
    for (int i = 0; i < 100; ++i) m.at(b, i) = -2.0f;
  const Pose2 pose{0.3, 0.2, 0.4};
  auto warp = Make(GlFilter::kBox);
  ASSERT_NE(warp, nullptr);
  GridPatch p;
  p.reset(ModelFootprint(m, pose, 0.05), 0.05);
  ASSERT_TRUE(warp->warp(m, pose, p).ok());
  double worst = 0.0;
  for (int64_t iy = p.region.min_y; iy < p.region.max_y; ++iy)
    for (int64_t ix = p.region.min_x; ix < p.region.max_x; ++ix) {
      const double rho = std::hypot((ix + 0.5) * 0.05 - pose.x_m, (iy + 0.5) * 0.05 - pose.y_m);
      if (rho > 0.15 && rho < 4.9) worst = std::max(worst, std::abs(p.at(ix, iy) + 2.0));
    }
  EXPECT_LT(worst, 1e-3);  // across the seam too (float shader maths: 5e-5 relative)
}

}  // namespace
}  // namespace tessera
