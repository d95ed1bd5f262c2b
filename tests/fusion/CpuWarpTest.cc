#include "fusion/CpuWarp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fusion/ExactOverlayWarp.h"
#include "fusion/SamplingWarp.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using testing::Compare;
using testing::Diff;
using testing::Patch;
using testing::SyntheticScan;
using testing::Wedge;
using testing::kEmp;
using testing::kOcc;

CpuWarp OneThread() {
  CpuWarpOptions o;
  o.thread_count = 1;
  return CpuWarp(o);
}

TEST(CpuWarp, CellsInsideOneUniformRegionGetItsValue) {
  CpuWarp warp = OneThread();
  GridPatch p = Patch(-10, -10, 10, 10, 0.5);
  ASSERT_TRUE(warp.warp(Wedge(std::vector<float>(10, 2.0f), 10.0 / 10), Pose2{}, p).ok());
  // Angular weights sum to exactly dx and the radial box of a uniform beam is exact,
  // so only float rounding remains.
  EXPECT_FLOAT_EQ(p.at(6, 0), 2.0f);    // [3, 3.5] x [0, 0.5]
  EXPECT_FLOAT_EQ(p.at(6, -1), 2.0f);   // mirrored below the axis
  EXPECT_FLOAT_EQ(p.at(-6, 0), 0.0f);   // behind the sensor: exactly 0
  EXPECT_FLOAT_EQ(p.at(1, 8), 0.0f);    // outside the ±45° footprint: exactly 0
  EXPECT_FLOAT_EQ(p.at(-10, -10), 0.0f);
}

TEST(CpuWarp, CellAcrossARadialBoundaryGetsTheBoxAverage) {
  // Sensor at (0.5, 0.5), 1 m cells, 1 m radial cells with values 0, 0, 1, 3. World
  // cell (3, 0) is [3, 4] x [0, 1]: centred at rho = 3 on the beam axis, so its radial
  // box [2.5, 3.5] takes half of radial cells 2 and 3: (1 + 3) / 2 = 2 (the tent of
  // eq. 24-25). The exact overlay bends with the arc rho = 3: the part inside is
  // ∫_{-1/2}^{1/2} (sqrt(9 - y²) - 5/2) dy = 0.48605, i.e. 0.48605 + 0.51395 * 3 = 2.0279:
  // the box is within 0.03 of it (the sagitta of one arc across one cell).
  CpuWarp warp = OneThread();
  GridPatch p = Patch(0, -4, 6, 5, 1.0);
  ASSERT_TRUE(warp.warp(Wedge({0.0f, 0.0f, 1.0f, 3.0f}, 1.0), Pose2{0.5, 0.5, 0.0}, p).ok());
  EXPECT_NEAR(p.at(3, 0), 2.0f, 1e-6);
  EXPECT_NEAR(p.at(3, 0), 2.0279f, 0.03);
}

TEST(CpuWarp, CellOnABeamBoundaryTakesHalfOfEach) {
  // Two beams of 90° each: beam 0 covers [-90°, 0°] with 4, beam 1 [0°, 90°] with 8.
  // A cell centred on the x axis is cut in two equal halves by the boundary ray.
  PolarModel m({-M_PI / 4, M_PI / 2, 2, M_PI / 2}, {0.0, 1.0, 10});
  for (int i = 0; i < 10; ++i) m.at(0, i) = 4.0f, m.at(1, i) = 8.0f;
  CpuWarp warp = OneThread();
  GridPatch p = Patch(-10, -10, 10, 10, 0.5);
  ASSERT_TRUE(warp.warp(m, Pose2{0.0, 0.25, 0.0}, p).ok());  // cell (8, 0): centre (4.25, 0) in the sensor frame
  EXPECT_NEAR(p.at(8, 0), 6.0f, 1e-5);
  EXPECT_NEAR(p.at(8, 2), 8.0f, 1e-5);   // wholly in beam 1
  EXPECT_NEAR(p.at(8, -2), 4.0f, 1e-5);  // wholly in beam 0
}

TEST(CpuWarp, CellOnTheFieldOfViewEdgeTakesItsInsideFraction) {
  // The ±45° wedge's edge y = x passes through the centre of cell [3, 3.5] x [3, 3.5]
  // (diagonally): half of its area is inside. The angular weight measures the
  // perpendicular distance to the edge, which is exact for this symmetric cut.
  CpuWarp warp = OneThread();
  GridPatch p = Patch(0, 0, 20, 20, 0.5);
  ASSERT_TRUE(warp.warp(Wedge(std::vector<float>(20, 4.0f), 1.0), Pose2{-0.25, -0.25, 0.0}, p).ok());
  EXPECT_NEAR(p.at(7, 7), 2.0f, 1e-5);
}

TEST(CpuWarp, FollowsTheSensorPose) {
  // Sensor at (10, 5) looking north.
  CpuWarp warp = OneThread();
  GridPatch p = Patch(0, 0, 60, 60, 0.5);
  ASSERT_TRUE(warp.warp(Wedge(std::vector<float>(10, -1.5f), 1.0), Pose2{10.0, 5.0, M_PI / 2}, p).ok());
  EXPECT_FLOAT_EQ(p.at(20, 16), -1.5f);  // (10.25, 8.25): 3.25 m ahead
  EXPECT_FLOAT_EQ(p.at(26, 10), 0.0f);   // beside the sensor, outside ±45°
  EXPECT_FLOAT_EQ(p.at(20, 6), 0.0f);    // behind
}

TEST(CpuWarp, ReversedBeamOrderIsTheSameModel) {
  // The same scan listed clockwise (negative increment) must land identically.
  const PolarModel ccw = SyntheticScan();
  const BeamGeometry& g = ccw.beams();
  PolarModel cw({g.angleOf(g.beam_count - 1), -g.angle_increment_rad, g.beam_count, g.beam_aperture_rad}, ccw.radial());
  for (int b = 0; b < g.beam_count; ++b)
    for (int i = 0; i < ccw.radial().cell_count; ++i) cw.at(b, i) = ccw.at(g.beam_count - 1 - b, i);
  CpuWarp warp = OneThread();
  const Pose2 pose{1.0, -2.0, 0.3};
  GridPatch a, b;
  a.reset(ModelFootprint(ccw, pose, 0.05), 0.05);
  b.reset(a.region, 0.05);
  ASSERT_TRUE(warp.warp(ccw, pose, a).ok());
  ASSERT_TRUE(warp.warp(cw, pose, b).ok());
  EXPECT_LT(Compare(a, b).max, 1e-4);  // the beam angles differ only by rounding
}

// The real test: a 361-beam scan at a pose with a non-axis yaw and negative
// coordinates, against the exact overlay and against adaptive sampling.
TEST(CpuWarp, SyntheticScanMatchesTheExactOverlay) {
  const PolarModel m = SyntheticScan();
  const Pose2 pose{-12.34, -4.71, 0.7};
  // 20 m x 20 m centred on the sensor: the whole room.
  const int64_t cx = static_cast<int64_t>(std::floor(pose.x_m / 0.05)), cy = static_cast<int64_t>(std::floor(pose.y_m / 0.05));
  GridPatch cpu = Patch(cx - 200, cy - 200, cx + 200, cy + 200, 0.05), exact = cpu, sampling = cpu;
  CpuWarp warp;
  ASSERT_TRUE(warp.warp(m, pose, cpu).ok());
  ASSERT_TRUE(ExactOverlayWarp().warp(m, pose, exact).ok());
  ASSERT_TRUE(SamplingWarp().warp(m, pose, sampling).ok());
  // The documented bound (docs/warp.md; Table I reports 0.15 / 18 for the GPU): mean
  // <= 0.05 and max <= 5 over the 400 x 400 cells, well above what the box filter gives
  // (it reproduces area fractions except for the curvature of arcs and beam edges
  // inside one cell).
  const Diff to_exact = Compare(cpu, exact);
  EXPECT_LE(to_exact.mean, 0.05);
  EXPECT_LE(to_exact.max, 5.0);
  // Sampling point-samples cells beyond ~6 m, so at hit cells it is off the exact
  // value by up to |l_occ - l_emp|; only its mean is comparable.
  EXPECT_LE(Compare(cpu, sampling).mean, 0.05);
  // Outside the field of view (behind the sensor) every cell is exactly 0.
  const Eigen::Vector2d behind = pose * Eigen::Vector2d(-3.0, 0.4);
  EXPECT_EQ(cpu.at(static_cast<int64_t>(std::floor(behind.x() / 0.05)), static_cast<int64_t>(std::floor(behind.y() / 0.05))),
            0.0f);
}

TEST(CpuWarp, NearTheSensorCellsAverageTheBeamsTheyCover) {
  // Within a few cells of the sensor a cell spans tens of beams (minification): the
  // value must still be the area average. Compared with the exact overlay on the cells
  // within 3 m (where rho < dx / sin(0.5°) and the summed-area path runs).
  const PolarModel m = SyntheticScan();
  const Pose2 pose{0.61, -0.37, -2.2};
  GridPatch cpu, exact;
  const int64_t cx = static_cast<int64_t>(std::floor(pose.x_m / 0.05)), cy = static_cast<int64_t>(std::floor(pose.y_m / 0.05));
  cpu.reset({cx - 60, cy - 60, cx + 60, cy + 60}, 0.05);
  exact.reset(cpu.region, 0.05);
  ASSERT_TRUE(OneThread().warp(m, pose, cpu).ok());
  ASSERT_TRUE(ExactOverlayWarp().warp(m, pose, exact).ok());
  const Diff d = Compare(cpu, exact);
  // Near cells mostly see l_emp of every beam; the error is at the field-of-view edges
  // through the sensor and at the few supersampled cells (8 x 8 lattice by default: a
  // straight edge misclassifies at most one lattice row, 1/8 of |l_emp|, and the polar-
  // rectangle approximation of a cell a few cells away), well inside these bounds.
  EXPECT_LE(d.mean, 0.05);
  EXPECT_LE(d.max, 1.0);
}

// The cpu warp's formula for a cell nearer than rho1 = (dx/2) / sin(beam step), with the
// beams of positive weight found by trying every beam: the warp computes that set from
// the cell's angle in O(1) (fusion/cpu/CellKernels.h, nearInterval), and this checks it picks
// exactly those. In the field-of-view frame (here the sensor frame: the fan is
// symmetric about x). Value = [sum of the two end beams' max(0, w) x box + (sum of the
// whole beams' w) x (their mean box)] / (dx x box width), w the angular weight (dx/2
// clipped distances to the beam's two edge rays), box the integral of the beam's
// values over the radial cells [u - 1/2, u + 1/2] (dx = radial cell here).
double NearCellByEveryBeam(const PolarModel& m, double px, double py, double dx) {
  const BeamGeometry& g = m.beams();
  const double h = 0.5 * dx, inc = g.angle_increment_rad, half = 0.5 * std::min(g.beam_aperture_rad, inc);
  const double first = -0.5 * (g.beam_count - 1) * inc;
  const double rho = std::hypot(px, py), u = (rho - m.radial().first_range_m) / m.radial().cell_m;
  auto weight = [&](int j) {
    const double c = first + j * inc;
    const double lo = std::cos(c - half) * py - std::sin(c - half) * px;
    const double hi = std::cos(c + half) * py - std::sin(c + half) * px;
    return std::min(h, lo) + std::min(h, -hi);
  };
  auto box = [&](int j) {  // over radial cells [u - 1/2, u + 1/2]
    double sum = 0.0;
    for (int k = static_cast<int>(std::floor(u - 0.5)); k <= static_cast<int>(std::floor(u + 0.5)); ++k) {
      if (k < 0 || k >= m.radial().cell_count) continue;
      const double overlap = std::min(u + 0.5, k + 1.0) - std::max(u - 0.5, static_cast<double>(k));
      if (overlap > 0.0) sum += overlap * m.at(j, k);
    }
    return sum;
  };
  int ja = -1, jb = -1;
  for (int j = 0; j < g.beam_count; ++j)
    if (weight(j) > 0.0) {
      if (ja < 0) ja = j;
      EXPECT_TRUE(jb < 0 || jb == j - 1) << "the beams of positive weight are not one interval";
      jb = j;
    }
  if (ja < 0) return 0.0;
  double sum = std::max(0.0, weight(ja)) * box(ja);
  if (jb > ja) sum += std::max(0.0, weight(jb)) * box(jb);
  if (jb > ja + 1) {
    double w = 0.0, boxes = 0.0;
    for (int j = ja + 1; j < jb; ++j) w += weight(j), boxes += box(j);
    sum += w * boxes / (jb - ja - 1);
  }
  return sum / dx;  // box width 1 radial cell
}

TEST(CpuWarp, NearCellsTakeExactlyTheBeamsOfPositiveWeight) {
  // Every beam and radial cell different (fixed formula, no randomness), so that one
  // beam too many or too few at either end of the interval shows. Beams stand in
  // model order counter-clockwise, centred on x, as the reference assumes.
  PolarModel m({-M_PI / 2, M_PI / 360, 361, M_PI / 360}, {0.0, 0.05, 80});
  for (int b = 0; b < 361; ++b)
    for (int i = 0; i < 80; ++i) m.at(b, i) = static_cast<float>(std::sin(0.37 * b + 0.11 * i) + 0.01 * i);
  const double dx = 0.05, rho1 = 0.5 * dx / std::sin(M_PI / 360);
  const Pose2 pose{0.61, -0.37, -2.2};
  const int64_t cx = static_cast<int64_t>(std::floor(pose.x_m / dx)), cy = static_cast<int64_t>(std::floor(pose.y_m / dx));
  GridPatch cpu = Patch(cx - 60, cy - 60, cx + 60, cy + 60, dx);
  ASSERT_TRUE(OneThread().warp(m, pose, cpu).ok());
  const Pose2 T_sensor_world = pose.inverse();
  int checked = 0;
  double worst = 0.0;
  for (int64_t y = cpu.region.min_y; y < cpu.region.max_y; ++y)
    for (int64_t x = cpu.region.min_x; x < cpu.region.max_x; ++x) {
      const Eigen::Vector2d p = T_sensor_world * Eigen::Vector2d((x + 0.5) * dx, (y + 0.5) * dx);
      const double rho = p.norm();
      // Between the supersampled disc (2 cells) and rho1 (2.86 m), away from both edges.
      if (rho < 2.0 * dx * 1.001 || rho > rho1 * 0.999) continue;
      const double want = NearCellByEveryBeam(m, p.x(), p.y(), dx);
      worst = std::max(worst, std::abs(cpu.at(x, y) - want));
      ++checked;
    }
  // Float output of sums of up to ~100 beams of |value| <= 2: 1e-4 is ~50 float ulps
  // of the largest values; a beam gained or lost at an interval end moves a cell by
  // w x box / dx, up to ~1 here (starting the interval one beam late: 0.76).
  EXPECT_LE(worst, 1e-4);
  EXPECT_GT(checked, 5000);  // the half disc of radius 2.86 m holds ~5,100 cells
}

TEST(CpuWarp, SamePoseGivesTheSameBits) {
  const PolarModel m = SyntheticScan();
  const Pose2 pose{3.3, -7.1, 2.9};
  GridPatch a, b;
  a.reset(ModelFootprint(m, pose, 0.05), 0.05);
  b.reset(a.region, 0.05);
  CpuWarp warp;
  ASSERT_TRUE(warp.warp(m, pose, a).ok());
  ASSERT_TRUE(warp.warp(m, pose, b).ok());
  EXPECT_EQ(a.values, b.values);
}

TEST(CpuWarp, ThreadCountDoesNotChangeTheResult) {
  const PolarModel m = SyntheticScan();
  const Pose2 pose{-0.8, 2.2, -1.1};
  GridPatch one, four;
  one.reset(ModelFootprint(m, pose, 0.05), 0.05);
  four.reset(one.region, 0.05);
  CpuWarpOptions o;
  o.thread_count = 4;
  o.rows_per_task = 3;  // many small tasks, interleaved between the threads
  CpuWarp threaded(o);
  EXPECT_EQ(threaded.threadCount(), 4);
  ASSERT_TRUE(OneThread().warp(m, pose, one).ok());
  ASSERT_TRUE(threaded.warp(m, pose, four).ok());
  EXPECT_EQ(one.values, four.values);
}

TEST(CpuWarp, OverwritesWhatThePatchHeld) {
  const PolarModel m = SyntheticScan();
  GridPatch p;
  p.reset(ModelFootprint(m, Pose2{}, 0.05), 0.05);
  GridPatch fresh = p;
  std::fill(p.values.begin(), p.values.end(), 123.0f);
  CpuWarp warp = OneThread();
  ASSERT_TRUE(warp.warp(m, Pose2{}, p).ok());
  ASSERT_TRUE(warp.warp(m, Pose2{}, fresh).ok());
  EXPECT_EQ(p.values, fresh.values);
}

TEST(CpuWarp, GapsBetweenNarrowBeamsStayEmpty) {
  // Four beams 20° apart, each 5° wide: cells between beams get 0 (or the fraction of
  // a beam edge crossing them), cells on a beam axis the beam's value.
  PolarModel m({-0.5236, 0.3491, 4, 0.0873}, {0.0, 0.1, 100});
  for (int b = 0; b < 4; ++b)
    for (int i = 0; i < 100; ++i) m.at(b, i) = 1.0f;
  CpuWarp warp = OneThread();
  GridPatch p = Patch(0, -80, 100, 80, 0.1);
  ASSERT_TRUE(warp.warp(m, Pose2{}, p).ok());
  GridPatch exact = p;
  ASSERT_TRUE(ExactOverlayWarp().warp(m, Pose2{}, exact).ok());
  // At 8 m a 5° beam is 70 cm wide (7 cells) and the gaps 2.1 m.
  const double a = -0.5236 + 0.3491;  // beam 1
  EXPECT_FLOAT_EQ(p.at(static_cast<int64_t>(8 * std::cos(a) / 0.1), static_cast<int64_t>(std::floor(8 * std::sin(a) / 0.1))), 1.0f);
  const double gap = a + 0.3491 / 2;
  EXPECT_FLOAT_EQ(p.at(static_cast<int64_t>(8 * std::cos(gap) / 0.1), static_cast<int64_t>(std::floor(8 * std::sin(gap) / 0.1))), 0.0f);
  const Diff d = Compare(p, exact);
  // Area fraction vs the overlay's polygons: edges of a 5° beam are straight enough
  // within a 10 cm cell; the largest difference is at the sensor's own cells, where a
  // 16 x 16 lattice resolves a 5° beam to about 1/16 of the cell.
  EXPECT_LE(d.mean, 0.01);
  EXPECT_LE(d.max, 0.1);
}

// The sparse form walks only candidate cells: for a 180° scan no run reaches behind
// the sensor (beyond the corner cells' margin), and no run goes past the longest
// beam's reach, however large the clip.
TEST(CpuWarp, SparseRunsStayInTheFieldOfViewAndReach) {
  PolarModel m({-M_PI / 2, M_PI / 360, 361, M_PI / 360}, {0.0, 0.05, 1639});
  for (int b = 0; b < 361; ++b)
    for (int i = 0; i < 100 + b; ++i) m.at(b, i) = -1.0f;  // reach 5 m to 23 m
  const Pose2 pose{3.0, -2.0, 0.7};
  SparsePatch sp;
  ASSERT_TRUE(OneThread().warpSparse(m, pose, {-100000, -100000, 100000, 100000}, 0.05, sp).ok());
  ASSERT_FALSE(sp.runs.empty());
  const double fx = std::cos(pose.yaw_rad), fy = std::sin(pose.yaw_rad);
  int64_t cells = 0;
  for (const CellRun& r : sp.runs)
    for (int64_t ix = r.x0; ix < r.x1; ++ix, ++cells) {
      const double dx = (ix + 0.5) * 0.05 - pose.x_m, dy = (r.iy + 0.5) * 0.05 - pose.y_m;
      // Behind the sensor: at most the candidate polygon's extra slot past each edge of
      // the field of view (0.5° at 23 m: 0.2 m) and three cells of rounding.
      ASSERT_GE(dx * fx + dy * fy, -0.4) << ix << ", " << r.iy;
      ASSERT_LE(std::hypot(dx, dy), 23.05 + 0.2) << ix << ", " << r.iy;
    }
  // The half disc of radius 23 m holds 0.5 pi 23^2 / 0.05^2 = 332,000 cells; its
  // bounding box 423,000. The candidates follow the beams' reach (5 m to 23 m).
  EXPECT_LT(cells, 240000);
  EXPECT_EQ(cells, static_cast<int64_t>(sp.values.size()));
}

TEST(CpuWarp, FullTurnScannerWrapsAround) {
  // 360 beams of 1° (a spinning 2D lidar) in a uniform disc of 5 m: every cell within
  // the disc gets the value, including across the ±180° seam behind the sensor.
  PolarModel m({-M_PI, M_PI / 180, 360, M_PI / 180}, {0.0, 0.05, 100});
  for (int b = 0; b < 360; ++b)
    for (int i = 0; i < 100; ++i) m.at(b, i) = -2.0f;
  CpuWarp warp = OneThread();
  const Pose2 pose{0.3, 0.2, 0.4};
  GridPatch p;
  p.reset(ModelFootprint(m, pose, 0.05), 0.05);
  ASSERT_TRUE(warp.warp(m, pose, p).ok());
  double worst = 0.0;
  for (int64_t iy = p.region.min_y; iy < p.region.max_y; ++iy)
    for (int64_t ix = p.region.min_x; ix < p.region.max_x; ++ix) {
      const double dx = (ix + 0.5) * 0.05 - pose.x_m, dy = (iy + 0.5) * 0.05 - pose.y_m;
      const double rho = std::hypot(dx, dy);
      if (rho > 0.15 && rho < 4.9) worst = std::max(worst, std::abs(p.at(ix, iy) + 2.0));
      if (rho > 5.1) {
        ASSERT_EQ(p.at(ix, iy), 0.0f);
      }
    }
  // Inside, the angular weights of a full turn sum to dx (1e-5: rounding); the first
  // and last beams meet at the seam, whose cells the walk covers from both sides.
  EXPECT_LT(worst, 1e-4);
}

TEST(CpuWarp, ASmallWindowGivesTheSameCellsAsALargeOne) {
  // Beams that carry information far past the window (a no-return beam keeps its
  // no-impact value out to the maximum range) are read only as far as the window can
  // reach: the cells of a small window must be those of a large one, bit for bit.
  PolarModel m = SyntheticScan();
  for (int b = 100; b < 140; ++b)
    for (int i = 0; i < m.radial().cell_count; ++i) m.at(b, i) = -0.4f;  // 20 m of "no impact"
  const Pose2 pose{0.3, 0.2, 0.7};
  GridPatch small = Patch(-20, -20, 40, 30, 0.05), large = Patch(-500, -500, 500, 500, 0.05);
  CpuWarp warp = OneThread();
  ASSERT_TRUE(warp.warp(m, pose, small).ok());
  ASSERT_TRUE(warp.warp(m, pose, large).ok());
  int64_t informed = 0;
  for (int64_t iy = small.region.min_y; iy < small.region.max_y; ++iy)
    for (int64_t ix = small.region.min_x; ix < small.region.max_x; ++ix) {
      ASSERT_EQ(small.at(ix, iy), large.at(ix, iy)) << ix << ", " << iy;
      informed += small.at(ix, iy) != 0.0f;
    }
  EXPECT_GT(informed, 800);  // the window is not trivially empty (about half its 3,000 cells)
  // Far out along the no-impact beams (about 8-15 m) the large window holds their value.
  int64_t far = 0;
  for (int64_t iy = large.region.min_y; iy < large.region.max_y; ++iy)
    for (int64_t ix = large.region.min_x; ix < large.region.max_x; ++ix) {
      const double x = (ix + 0.5) * 0.05 - pose.x_m, y = (iy + 0.5) * 0.05 - pose.y_m;
      if (x * x + y * y > 15.0 * 15.0 && std::abs(large.at(ix, iy) + 0.4f) < 1e-4f) ++far;
    }
  EXPECT_GT(far, 100);
}

TEST(CpuWarp, AModelChangedBetweenWarpsIsReadAfresh) {
  // The warp keeps per-scan tables and the model caches its extents: a second warp of
  // the same (changed) model object, and a warp after one of another beam geometry,
  // must equal a fresh warp.
  PolarModel m = SyntheticScan();
  const Pose2 pose{-0.8, 2.2, -1.1};
  CpuWarp warp = OneThread();
  GridPatch first;
  first.reset(ModelFootprint(m, pose, 0.05), 0.05);
  ASSERT_TRUE(warp.warp(m, pose, first).ok());
  for (int b = 170; b < 190; ++b) {  // beams that ended at the far wall (9 m) now reach 15 m
    for (int i = 0; i < 299; ++i) m.at(b, i) = kEmp;
    m.at(b, 299) = kOcc;
  }
  const PolarModel other = Wedge(std::vector<float>(10, 2.0f), 0.5);
  GridPatch wedge = Patch(-10, -10, 10, 10, 0.5);
  ASSERT_TRUE(warp.warp(other, Pose2{}, wedge).ok());
  GridPatch again, fresh;
  again.reset(ModelFootprint(m, pose, 0.05), 0.05);
  fresh.reset(again.region, 0.05);
  ASSERT_TRUE(warp.warp(m, pose, again).ok());
  ASSERT_TRUE(OneThread().warp(m, pose, fresh).ok());
  EXPECT_EQ(again.values, fresh.values);
  EXPECT_NE(first.region.max_x - first.region.min_x, 0);
  // The changed beams now inform cells behind that wall: 10 m along beam 180 (0°).
  const double a = m.beams().angleOf(180) + pose.yaw_rad;
  const double wx = pose.x_m + 10.0 * std::cos(a), wy = pose.y_m + 10.0 * std::sin(a);
  EXPECT_NEAR(again.at(static_cast<int64_t>(std::floor(wx / 0.05)), static_cast<int64_t>(std::floor(wy / 0.05))), kEmp, 1e-3);
}

TEST(CpuWarp, RejectsBadInput) {
  CpuWarpOptions o;
  o.thread_count = -1;
  CpuWarp bad(o);
  GridPatch p = Patch(0, 0, 4, 4, 1.0);
  const PolarModel m = Wedge({1.0f}, 1.0);
  auto s = bad.warp(m, Pose2{}, p);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  CpuWarp warp = OneThread();
  p.values.resize(3);
  s = warp.warp(m, Pose2{}, p);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInconsistent);
  p = Patch(0, 0, 4, 4, 1.0);
  s = warp.warp(m, Pose2{std::nan(""), 0.0, 0.0}, p);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
}

}  // namespace
}  // namespace tessera
