// The same checks over every warp backend (docs/design.md): hand-computed
// grids, the grid's own symmetries, and the error against the exact map overlay on
// a real scan, each within the backend's documented bound (docs/warp.md). A backend
// that cannot start here (not built, no EGL device) is a clear skip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "fusion/ExactOverlayWarp.h"
#include "fusion/WarpBackendFactory.h"
#include "support/GlRequired.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using testing::Patch;
using testing::Wedge;

// How a backend treats a cell wholly inside a uniform region of one beam.
enum class InteriorRule {
  kEveryCellInside,  // area-weighted backends: every cell inside the footprint gets v
  kCellsOnTheRay,    // line drawing: only cells the beam's centre ray crosses get v
};

struct Expectations {
  InteriorRule interior;
  float interior_tolerance;       // |g - v| allowed inside a uniform region
  double symmetry_mismatch_share; // share of cells allowed to differ under a grid symmetry
  double symmetry_tolerance;      // |Δ| under which two cells count as equal there
  double mean_abs_err_max;        // against exact, real scan (cells touched by either)
  double max_abs_err_max;
  double far_mean_abs_err_max;    // the same, cells at least 3 m from the sensor only
};

// Bounds, and why (docs/warp.md has the measurements):
// - Interior: weights (exact) or samples (sampling) of a cell inside one uniform
//   region add up to 1, so v is reproduced to float rounding; cpu and gl interpolate
//   in float textures, hence 1e-4.
// - Symmetries: exact is a function of the geometry only (cos/sin rounding moves
//   vertices by 1e-16 m). sampling, line, cpu and gl decide "which beam, which radial
//   cell" per point, and a point on a boundary in one pose can fall on the other side
//   after rounding in the mapped pose, so a few cells may differ (the bound is a small
//   share of the touched cells). Equal means |Δ| <= 1e-5 (rounding of vertex positions
//   and float sums), except for gl: texture units compute filter weights and
//   coordinates in reduced precision (llvmpipe: 8-bit sub-texel weights), so the same
//   texel read from two poses differs by a fraction of its neighbours' difference;
//   bound 5e-4, still far below any model value.
// - Against exact on the CSAIL scans (20 m x 20 m at 5 cm; "far" = cells >= 3 m away):
//   * cpu, gl: the documented target, mean <= 0.05, max <= 5.
//   * sampling: misses that target (docs/warp.md).
//     Beyond rho_1 = dx^2 / (drho dtheta) = 5.7 m SamplingWarp takes one sample per
//     cell, so a cell that the hit's radial cell covers in part reads all of l_occ or
//     all of l_emp: the error is up to |l_occ - l_emp| (about 10.4 + 3.5 here), hence
//     max 14. Mean: 0.25, the paper's Table I row is 0.11 (max 19).
//   * line: Table I gives mean 0.98, max 55 for one outdoor SICK scan. Far from the
//     sensor we measure 1.46 (bound 2, twice the paper's). Overall the mean is 5.5 and
//     the max 1227 because the summing rule (fusion/LineWarp.h) adds every beam that
//     crosses a cell: each of the 361 beams crosses the sensor's own cell, so there
//     |line - exact| reaches about 361·|l_emp| (|l_emp| <= 3.5 with the default Dirac
//     options), hence max 361·4; indoors a large share of the touched cells lies
//     within 1 m, where the mean error is about 45, hence mean 10. Between 1 and 3 m
//     the max is 54, the paper's 55. These bounds document how poor line drawing is;
//     they are not a target.
Expectations ExpectationsFor(WarpBackendKind kind) {
  switch (kind) {
    case WarpBackendKind::kExact: return {InteriorRule::kEveryCellInside, 0.0f, 0.0, 1e-5, 1e-9, 1e-9, 1e-9};
    case WarpBackendKind::kSampling: return {InteriorRule::kEveryCellInside, 0.0f, 0.005, 1e-5, 0.25, 14.0, 0.3};
    case WarpBackendKind::kLine: return {InteriorRule::kCellsOnTheRay, 0.0f, 0.005, 1e-5, 10.0, 361 * 4.0, 2.0};
    case WarpBackendKind::kCpu: return {InteriorRule::kEveryCellInside, 1e-4f, 0.005, 1e-5, 0.05, 5.0, 0.05};
    case WarpBackendKind::kGl: return {InteriorRule::kEveryCellInside, 1e-4f, 0.005, 5e-4, 0.05, 5.0, 0.05};
    case WarpBackendKind::kGlTexture: break;  // not in this suite (SuiteKinds)
  }
  return {InteriorRule::kEveryCellInside, 0.0f, 0.0, 0.0, 0.0, 0.0, 0.0};
}

// The SICK geometry of the CSAIL log: 361 beams over 180°, 0.5° apart, 5 cm radial cells.
BeamGeometry Sick361() { return {-M_PI / 2, M_PI / 360, 361, M_PI / 360}; }
RadialGeometry Sick361Radial() { return {0.0, 0.05, 1639}; }

// A scan-like model: per beam, l_emp before a pseudo-random hit cell and l_occ at it.
PolarModel ScanLike(int beams, double fov_rad, int cells, double radial_cell_m, uint32_t seed) {
  const double step = fov_rad / (beams - 1);
  PolarModel m({-fov_rad / 2, step, beams, step}, {0.0, radial_cell_m, cells});
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> hit(cells / 4, cells - 1);
  for (int b = 0; b < beams; ++b) {
    const int z = hit(rng);
    for (int i = 0; i < z; ++i) m.at(b, i) = -1.25f;
    m.at(b, z) = 3.5f;
  }
  return m;
}

class WarpBackendSuite : public ::testing::TestWithParam<WarpBackendKind> {
 protected:
  void SetUp() override {
    auto made = MakeWarpBackend(GetParam());
    if (!made && IsGlBackend(GetParam()))
      TESSERA_GL_UNAVAILABLE("backend '" << ToString(GetParam()) << "' unavailable: " << made.error().ToString());
    if (!made) GTEST_SKIP() << "backend '" << ToString(GetParam()) << "' unavailable: " << made.error().ToString();
    backend_ = std::move(*made);
    expect_ = ExpectationsFor(GetParam());
  }
  std::unique_ptr<WarpBackend> backend_;
  Expectations expect_{};
};

TEST_P(WarpBackendSuite, NameMatchesKind) { EXPECT_EQ(backend_->name(), ToString(GetParam())); }

TEST_P(WarpBackendSuite, UniformWedgeGivesItsValueInside) {
  GridPatch p = Patch(-20, -20, 20, 20, 0.5);
  ASSERT_TRUE(backend_->warp(Wedge(2.0f, 10.0, 10.0), Pose2{}, p).ok());
  // Cells on the ray (row y in [0, 0.5]), wholly inside the ±45° sector and the 10 m range.
  for (int64_t ix : {1, 2, 6, 12, 18}) EXPECT_NEAR(p.at(ix, 0), 2.0f, expect_.interior_tolerance) << "ix " << ix;
  // Off the ray, still wholly inside: (3, 1.5)..(3.5, 2) and (7, -5)..(7.5, -4.5), at 45° - 9.5°, say.
  const float off_ray_expected = expect_.interior == InteriorRule::kEveryCellInside ? 2.0f : 0.0f;
  EXPECT_NEAR(p.at(6, 3), off_ray_expected, expect_.interior_tolerance);
  EXPECT_NEAR(p.at(14, -10), off_ray_expected, expect_.interior_tolerance);
  // Behind the sensor, outside the footprint, beyond the range: nothing.
  EXPECT_EQ(p.at(-6, 0), 0.0f);
  EXPECT_EQ(p.at(1, 8), 0.0f);     // (0.5, 4): at 83°
  EXPECT_EQ(p.at(-1, -10), 0.0f);  // (-0.5, -5)
  EXPECT_EQ(p.at(19, 10), 0.0f);   // (9.5, 5): 10.7 m away
}

TEST_P(WarpBackendSuite, RadialCellsLandAtTheirRadius) {
  // 1 m radial cells valued 1, 2, 3, ...; a 0.25 m cell of row 0 (on the ray) lying
  // wholly in radial cell k must read k.
  PolarModel m({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 8});
  for (int i = 0; i < 8; ++i) m.at(0, i) = static_cast<float>(i + 1);
  GridPatch p = Patch(0, -2, 36, 2, 0.25);
  ASSERT_TRUE(backend_->warp(m, Pose2{}, p).ok());
  EXPECT_NEAR(p.at(9, 0), 3.0f, expect_.interior_tolerance);   // x in [2.25, 2.5]: rho in ]2, 3]
  EXPECT_NEAR(p.at(21, 0), 6.0f, expect_.interior_tolerance);  // x in [5.25, 5.5]: rho in ]5, 6]
  EXPECT_NEAR(p.at(30, 0), 8.0f, expect_.interior_tolerance);  // x in [7.5, 7.75]
  EXPECT_EQ(p.at(35, 0), 0.0f);                                // x in [8.75, 9]: beyond 8 m
}

TEST_P(WarpBackendSuite, FollowsTheSensorPose) {
  // Sensor at (10, 5) looking north: the wedge now covers cells above it.
  GridPatch p = Patch(0, 0, 60, 60, 0.5);
  ASSERT_TRUE(backend_->warp(Wedge(-1.5f, 10.0, 10.0), Pose2{10.0, 5.0, M_PI / 2}, p).ok());
  EXPECT_NEAR(p.at(20, 16), -1.5f, expect_.interior_tolerance);  // (10.25, 8.25): on the ray, 3.25 m ahead
  EXPECT_EQ(p.at(26, 10), 0.0f);                                  // beside the sensor, outside ±45°
  EXPECT_EQ(p.at(20, 6), 0.0f);                                   // behind
}

// Rotations by multiples of 90° about the world origin (a grid vertex) and translations
// by whole cells map the grid onto itself: the mapped pose must give the mapped grid.
TEST_P(WarpBackendSuite, RotatingAndTranslatingTheSensorMovesTheResultWithIt) {
  const double c = 0.1;
  const PolarModel model = ScanLike(91, M_PI, 40, 0.1, 7);
  const Pose2 T0{0.1234, 0.4567, 0.3};
  GridPatch p0 = Patch(-50, -50, 50, 50, c);
  ASSERT_TRUE(backend_->warp(model, T0, p0).ok());
  int64_t touched = 0;
  for (float v : p0.values) touched += v != 0.0f;
  ASSERT_GT(touched, 100);

  struct Move {
    int quarter_turns;
    int64_t kx, ky;
  };
  for (const Move& mv : {Move{1, 0, 0}, Move{2, 7, -3}, Move{3, -11, 5}, Move{0, 13, 2}}) {
    const double x = T0.x_m, y = T0.y_m;
    double rx = x, ry = y;
    if (mv.quarter_turns == 1) rx = -y, ry = x;
    if (mv.quarter_turns == 2) rx = -x, ry = -y;
    if (mv.quarter_turns == 3) rx = y, ry = -x;
    const Pose2 T1{rx + mv.kx * c, ry + mv.ky * c, Pose2::NormalizeAngle(T0.yaw_rad + mv.quarter_turns * M_PI / 2)};
    auto map_cell = [&](int64_t ix, int64_t iy) -> std::pair<int64_t, int64_t> {
      int64_t jx = ix, jy = iy;
      if (mv.quarter_turns == 1) jx = -iy - 1, jy = ix;
      if (mv.quarter_turns == 2) jx = -ix - 1, jy = -iy - 1;
      if (mv.quarter_turns == 3) jx = iy, jy = -ix - 1;
      return {jx + mv.kx, jy + mv.ky};
    };
    // The image of p0's region (a square centred on the origin maps onto itself).
    GridPatch p1 = Patch(-50 + mv.kx, -50 + mv.ky, 50 + mv.kx, 50 + mv.ky, c);
    ASSERT_TRUE(backend_->warp(model, T1, p1).ok());
    int64_t mismatches = 0;
    double worst = 0.0;
    for (int64_t iy = -50; iy < 50; ++iy)
      for (int64_t ix = -50; ix < 50; ++ix) {
        const auto [jx, jy] = map_cell(ix, iy);
        const double d = std::abs(static_cast<double>(p0.at(ix, iy)) - p1.at(jx, jy));
        worst = std::max(worst, d);
        mismatches += d > expect_.symmetry_tolerance;
      }
    EXPECT_LE(static_cast<double>(mismatches), expect_.symmetry_mismatch_share * static_cast<double>(touched))
        << mv.quarter_turns << " quarter turns, shift (" << mv.kx << ", " << mv.ky << "): worst " << worst;
  }
}

// Error against exact on a real scan from the MIT CSAIL log (paper 000, Table I style).
TEST_P(WarpBackendSuite, ErrorAgainstExactOnARealScanIsWithinTheDocumentedBound) {
  const std::string path = testing::CsailLogPath();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "needs " << path;
  auto reader = CarmenLogReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.error().ToString();
  // Three scans spread over the first part of the log: 0, 100, 200.
  double sum = 0.0, worst = 0.0, far_sum = 0.0;
  int64_t cells = 0, far_cells = 0;
  int scan_index = 0;
  for (int wanted : {0, 100, 200}) {
    std::optional<CarmenScan> s;
    while ((s = reader->nextScan()) && scan_index++ < wanted) {
    }
    ASSERT_TRUE(s.has_value()) << "log ended before scan " << wanted;
    ASSERT_EQ(s->scan.geometry.beam_count, 361);
    auto model = BuildDiracModel(s->scan, DiracModelOptions{});
    ASSERT_TRUE(model.ok()) << model.error().ToString();
    const Pose2 T = s->scan.T_world_vehicle * s->scan.T_vehicle_sensor;
    // 20 m x 20 m at 5 cm, world-aligned, centred on the sensor.
    const double c = 0.05;
    const int64_t x0 = static_cast<int64_t>(std::floor((T.x_m - 10.0) / c));
    const int64_t y0 = static_cast<int64_t>(std::floor((T.y_m - 10.0) / c));
    GridPatch reference = Patch(x0, y0, x0 + 400, y0 + 400, c), got = reference;
    ExactOverlayWarp exact;
    ASSERT_TRUE(exact.warp(*model, T, reference).ok());
    ASSERT_TRUE(backend_->warp(*model, T, got).ok());
    for (int64_t iy = y0; iy < y0 + 400; ++iy)
      for (int64_t ix = x0; ix < x0 + 400; ++ix) {
        if (got.at(ix, iy) == 0.0f && reference.at(ix, iy) == 0.0f) continue;
        const double d = std::abs(static_cast<double>(got.at(ix, iy)) - reference.at(ix, iy));
        sum += d;
        worst = std::max(worst, d);
        ++cells;
        if (std::hypot((ix + 0.5) * c - T.x_m, (iy + 0.5) * c - T.y_m) >= 3.0) far_sum += d, ++far_cells;
      }
  }
  ASSERT_GT(cells, 10000);
  ASSERT_GT(far_cells, 1000);
  const double mean = sum / static_cast<double>(cells), far_mean = far_sum / static_cast<double>(far_cells);
  RecordProperty("mean_abs_err", std::to_string(mean));
  RecordProperty("max_abs_err", std::to_string(worst));
  RecordProperty("far_mean_abs_err", std::to_string(far_mean));
  const std::string summary = "mean " + std::to_string(mean) + ", max " + std::to_string(worst) + " over " +
                              std::to_string(cells) + " cells; mean " + std::to_string(far_mean) + " over the " +
                              std::to_string(far_cells) + " at 3 m or more";
  EXPECT_LE(mean, expect_.mean_abs_err_max) << summary;
  EXPECT_LE(worst, expect_.max_abs_err_max) << summary;
  EXPECT_LE(far_mean, expect_.far_mean_abs_err_max) << summary;
}

// The sparse form (what the fuser uses) is the dense one: every non-zero cell of the
// dense patch lies in a run with the same value, runs are sorted and disjoint, and no
// run leaves the clip. A clip much larger than the model's reach changes nothing.
TEST_P(WarpBackendSuite, SparseOutputEqualsTheDensePatch) {
  const PolarModel m = ScanLike(91, M_PI / 2, 120, 0.05, 7);
  const Pose2 pose{0.33, -0.21, 0.4};
  const double c = 0.05;
  // gl renders another window for the sparse form, so its texture coordinates round
  // differently: the same bound as under a grid symmetry.
  const float tol = static_cast<float>(expect_.symmetry_tolerance);
  GridPatch dense = Patch(-160, -160, 160, 160, c);
  ASSERT_TRUE(backend_->warp(m, pose, dense).ok());
  SparsePatch sparse;
  ASSERT_TRUE(backend_->warpSparse(m, pose, dense.region, c, sparse).ok());
  EXPECT_EQ(sparse.cell_m, c);
  int64_t nonzero = 0;
  for (size_t k = 0; k < sparse.runs.size(); ++k) {
    const CellRun& r = sparse.runs[k];
    ASSERT_LT(r.x0, r.x1);
    ASSERT_GE(r.x0, dense.region.min_x);
    ASSERT_LE(r.x1, dense.region.max_x);
    ASSERT_GE(r.iy, dense.region.min_y);
    ASSERT_LT(r.iy, dense.region.max_y);
    ASSERT_LE(r.offset + static_cast<size_t>(r.x1 - r.x0), sparse.values.size());
    if (k > 0) {
      const CellRun& q = sparse.runs[k - 1];
      ASSERT_TRUE(q.iy < r.iy || (q.iy == r.iy && q.x1 <= r.x0)) << "runs " << k - 1 << " and " << k;
    }
  }
  for (int64_t iy = dense.region.min_y; iy < dense.region.max_y; ++iy)
    for (int64_t ix = dense.region.min_x; ix < dense.region.max_x; ++ix) {
      const float d = dense.at(ix, iy);
      nonzero += d != 0.0f;
      ASSERT_NEAR(sparse.at(ix, iy), d, tol) << "cell " << ix << ", " << iy;
    }
  ASSERT_GT(nonzero, 1000);
  // A grid 16 times larger: the same runs.
  SparsePatch large;
  ASSERT_TRUE(backend_->warpSparse(m, pose, {-640, -640, 640, 640}, c, large).ok());
  GridPatch back = Patch(-160, -160, 160, 160, c);
  large.toDense(back);
  for (size_t k = 0; k < back.values.size(); ++k) ASSERT_NEAR(back.values[k], dense.values[k], tol) << k;
  EXPECT_EQ(large.bounds().min_x, sparse.bounds().min_x);
  EXPECT_EQ(large.bounds().max_y, sparse.bounds().max_y);
  // A clip that cuts the model: nothing outside it.
  SparsePatch cut;
  ASSERT_TRUE(backend_->warpSparse(m, pose, {0, 0, 40, 30}, c, cut).ok());
  ASSERT_FALSE(cut.runs.empty());
  for (const CellRun& r : cut.runs) {
    EXPECT_TRUE(r.x0 >= 0 && r.x1 <= 40 && r.iy >= 0 && r.iy < 30);
    for (int64_t ix = r.x0; ix < r.x1; ++ix) EXPECT_NEAR(cut.at(ix, r.iy), dense.at(ix, r.iy), tol);
  }
}

// Every backend but gl-texture, the paper's texture mapping, kept as its method and for
// comparison: its bilinear tent and isotropic mip levels smear a piecewise-constant
// model by design (a uniform wedge's edge, a radial cell's hit bleed into their
// neighbours; mean 0.24 against exact on the CSAIL scan), and the texture units'
// reduced-precision weights make the same cell differ by up to about 0.01 between two
// placements, so this suite's interior, symmetry and accuracy rules do not hold for it.
// Its own checks, with its bounds, are in GlWarpTest.cc (docs/gpu.md).
std::vector<WarpBackendKind> SuiteKinds() {
  std::vector<WarpBackendKind> kinds = AllWarpBackendKinds();
  kinds.erase(std::remove(kinds.begin(), kinds.end(), WarpBackendKind::kGlTexture), kinds.end());
  return kinds;
}

INSTANTIATE_TEST_SUITE_P(AllBackends, WarpBackendSuite, ::testing::ValuesIn(SuiteKinds()),
                         [](const ::testing::TestParamInfo<WarpBackendKind>& info) {
                           return std::string(ToString(info.param));
                         });

// --- The exact overlay's own invariants (only it exposes its weights) ----------------

// Cells wholly inside the field of view: every corner within the 180.5° sector, away
// from the apex, short of the maximum range.
bool WhollyInside(const Pose2& T, double c, int64_t ix, int64_t iy, double max_range_m) {
  const Pose2 T_sensor_world = T.inverse();
  for (int dx = 0; dx <= 1; ++dx)
    for (int dy = 0; dy <= 1; ++dy) {
      const Eigen::Vector2d p = T_sensor_world * Eigen::Vector2d((ix + dx) * c, (iy + dy) * c);
      if (p.norm() < 1e-3 || p.norm() > max_range_m || std::abs(std::atan2(p.y(), p.x())) > M_PI / 2 - 1e-3) return false;
    }
  return true;
}

TEST(ExactOverlayWarp, WeightsOfACellInsideTheFieldOfViewSumToOne) {
  ExactOverlayWarp exact;
  const Pose2 T{1.234, -0.567, 0.4};
  const double c = 0.05;
  const int64_t sx = static_cast<int64_t>(std::floor(T.x_m / c)), sy = static_cast<int64_t>(std::floor(T.y_m / c));
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> near(-6, 6), far(-300, 300);
  int checked = 0;
  for (int k = 0; k < 400 && checked < 60; ++k) {
    // Half next to the sensor (where tens of beams meet one cell), half up to 15 m away.
    const int64_t ix = sx + (k % 2 ? near(rng) : far(rng)), iy = sy + (k % 2 ? near(rng) : far(rng));
    if (!WhollyInside(T, c, ix, iy, 80.0)) continue;
    auto w = exact.overlapsOfGridCell(Sick361(), Sick361Radial(), T, c, ix, iy);
    ASSERT_TRUE(w.ok()) << w.error().ToString();
    double sum = 0.0;
    for (const PolarOverlap& o : *w) sum += o.weight;
    // 1e-9: the polygons tile the sector exactly; what is left is double rounding.
    EXPECT_NEAR(sum, 1.0, 1e-9) << "cell (" << ix << ", " << iy << ") with " << w->size() << " polar cells";
    ++checked;
  }
  EXPECT_GE(checked, 40);
}

TEST(ExactOverlayWarp, ACellAcrossTheFieldOfViewEdgeGetsLessThanOne) {
  ExactOverlayWarp exact;
  // The sensor at the origin looking +x: the footprint's edges are at ±90.25°, so
  // cell [0, 0.05] x [0.5, 0.55] (edge passes through x ∈ [-0.0024, 0]) is wholly
  // inside, and cell [-0.05, 0] x [0.5, 0.55] is about 5 % inside.
  auto inside = exact.overlapsOfGridCell(Sick361(), Sick361Radial(), Pose2{}, 0.05, 0, 10);
  auto edge = exact.overlapsOfGridCell(Sick361(), Sick361Radial(), Pose2{}, 0.05, -1, 10);
  ASSERT_TRUE(inside.ok() && edge.ok());
  double s_in = 0.0, s_edge = 0.0;
  for (const auto& o : *inside) s_in += o.weight;
  for (const auto& o : *edge) s_edge += o.weight;
  EXPECT_NEAR(s_in, 1.0, 1e-9);
  // ∫ over y in [0.5, 0.55] of y·tan(0.25°) dy / 0.05² = 0.525·0.0043633 / 0.05.
  EXPECT_NEAR(s_edge, 0.525 * std::tan(M_PI / 720) / 0.05, 1e-6);
}

TEST(ExactOverlayWarp, PolarCellPolygonsKeepTheSectorAreaWithinTheBound) {
  ExactOverlayWarp exact;
  const Pose2 T{0.3, 0.7, -1.1};
  const double c = 0.05;
  for (int b : {0, 180, 360})
    for (int i : {0, 1, 10, 100, 1000, 1638}) {
      auto w = exact.overlapsOfPolarCell(Sick361(), Sick361Radial(), T, c, b, i);
      ASSERT_TRUE(w.ok()) << w.error().ToString();
      double area = 0.0;
      for (const GridOverlap& o : *w) area += o.weight * c * c;
      const double r0 = i * 0.05, r1 = (i + 1) * 0.05;
      const double sector = 0.5 * (M_PI / 360) * (r1 * r1 - r0 * r0);
      // The documented bound on |polygon Δ sector| bounds the area difference too.
      EXPECT_LE(std::abs(area - sector), 1e-6 * sector) << "beam " << b << " cell " << i;
    }
}

TEST(ExactOverlayWarp, WarpIsTheWeightedSumOfTheModel) {
  ExactOverlayWarp exact;
  const PolarModel model = ScanLike(361, M_PI, 200, 0.05, 3);
  const Pose2 T{2.01, -3.02, 2.5};
  const double c = 0.05;
  const CellBounds fp = ModelFootprint(model, T, c);
  GridPatch p;
  p.reset(fp, c);
  ASSERT_TRUE(exact.warp(model, T, p).ok());
  std::mt19937 rng(5);
  std::uniform_int_distribution<int64_t> ux(fp.min_x, fp.max_x - 1), uy(fp.min_y, fp.max_y - 1);
  int nonzero = 0;
  for (int k = 0; k < 60; ++k) {
    const int64_t ix = ux(rng), iy = uy(rng);
    auto w = exact.overlapsOfGridCell(model.beams(), model.radial(), T, c, ix, iy);
    ASSERT_TRUE(w.ok());
    double g = 0.0;
    for (const PolarOverlap& o : *w) g += o.weight * model.at(o.beam, o.radial_cell);
    EXPECT_NEAR(p.at(ix, iy), g, 1e-5 * (1.0 + std::abs(g)));  // float output of a double sum
    nonzero += g != 0.0;
  }
  EXPECT_GT(nonzero, 5);
}

TEST(ExactOverlayWarp, CachesWeightsPerGeometryAndPose) {
  ExactOverlayWarp exact(ExactOverlayWarpOptions{1e-6, 8192, 2});
  const PolarModel model = ScanLike(91, M_PI, 40, 0.1, 9);
  GridPatch a = Patch(-50, -50, 50, 50, 0.1), b = a;
  ASSERT_TRUE(exact.warp(model, Pose2{0.5, 0.5, 0.0}, a).ok());
  ASSERT_TRUE(exact.warp(model, Pose2{0.5, 0.5, 0.0}, b).ok());
  EXPECT_EQ(exact.cacheStats().misses, 1u);
  EXPECT_EQ(exact.cacheStats().hits, 1u);
  EXPECT_EQ(a.values, b.values);
  ASSERT_TRUE(exact.warp(model, Pose2{0.5, 0.5, 0.1}, b).ok());
  ASSERT_TRUE(exact.warp(model, Pose2{0.6, 0.5, 0.0}, b).ok());  // evicts the first (2 entries)
  ASSERT_TRUE(exact.warp(model, Pose2{0.5, 0.5, 0.0}, b).ok());
  EXPECT_EQ(exact.cacheStats().misses, 4u);
  EXPECT_EQ(a.values, b.values);
}

TEST(ExactOverlayWarp, RefusesGeometriesItCannotMakeExactEnough) {
  // A 180° beam with 10 m radial cells needs about 1800 chords per arc to stay within
  // 1e-6 of the sector's area; 64 are allowed here.
  ExactOverlayWarp exact(ExactOverlayWarpOptions{1e-6, 64, 4});
  PolarModel m({0.0, 0.0, 1, M_PI}, {0.0, 10.0, 10});
  m.at(0, 0) = 1.0f;
  GridPatch p = Patch(0, 0, 10, 10, 1.0);
  auto s = exact.warp(m, Pose2{}, p);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kOutOfRange);
}

TEST(WarpBackendFactory, ParsesEveryNameAndRefusesOthers) {
  for (WarpBackendKind k : AllWarpBackendKinds()) {
    auto parsed = ParseWarpBackendKind(ToString(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
  auto bad = ParseWarpBackendKind("bresenham");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(AllWarpBackendKinds().size(), 6u);
}

}  // namespace
}  // namespace tessera
