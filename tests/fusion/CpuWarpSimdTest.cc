// CpuWarp's row kernels per instruction-set level (fusion/cpu/SimdLevel.h): each level
// gives the baseline's (kSse2, the scalar walk's) cells within the documented bound, on
// real scans, a simulated long-range one, a full-turn scanner and narrow beams with
// arbitrary values, and stays within the warp's target against the exact overlay. A
// level this CPU lacks is skipped, by name.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"
#include "fusion/CpuWarp.h"
#include "fusion/ExactOverlayWarp.h"
#include "fusion/ModelFootprint.h"
#include "fusion/cpu/SimdLevel.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

using cpu::SimdLevel;
using testing::Compare;
using testing::Patch;

std::unique_ptr<CpuWarp> Make(SimdLevel level) {
  CpuWarpOptions o;
  o.thread_count = 1;
  o.simd = level;
  return std::make_unique<CpuWarp>(o);
}

struct Input {
  PolarModel model;
  Pose2 T_world_sensor;
};

// The far cells' bound (fusion/cpu/LaneWalk.h): an edge's signed distance comes from
// the cell's angle, within 3e-9 rad of atan2, so by at most rho * 3e-9 m (plus the sine
// series' 3e-16 rad, and rounding); a weight has two edges and a cell at most three
// beams, each beam's box at most |v_max| times the cell, so the value moves by at most
// 6 * rho * 3e-9 / dx * v_max; then both results are rounded to float (two half ulps).
double Bound(double rho_max_m, double cell_m, double v_max, float value) {
  return 6.0 * (rho_max_m * 3e-9 + 1e-12) / cell_m * v_max + 1.2e-7 * std::abs(value) + 1e-12;
}

double MaxAbs(const PolarModel& m) {
  double v = 0.0;
  for (int b = 0; b < m.beams().beam_count; ++b)
    for (int i = 0; i < m.radial().cell_count; ++i) v = std::max(v, std::abs(static_cast<double>(m.at(b, i))));
  return v;
}

struct Agreement {
  int64_t cells = 0;
  int64_t differing = 0;  // not bit for bit
  double worst_over_bound = 0.0;
};

// Warps every input with the baseline and with `level` into a grid of `half_m` around
// the sensor; the runs must be the same and each value within the bound.
Agreement ExpectSameCells(SimdLevel level, const std::vector<Input>& inputs, double half_m, double cell_m) {
  auto baseline = Make(SimdLevel::kSse2);
  auto tested = Make(level);
  EXPECT_EQ(tested->simdLevel(), level);
  Agreement a;
  for (size_t n = 0; n < inputs.size(); ++n) {
    const Input& in = inputs[n];
    const Pose2& T = in.T_world_sensor;
    const int64_t half = static_cast<int64_t>(std::ceil(half_m / cell_m));
    const int64_t cx = static_cast<int64_t>(std::floor(T.x_m / cell_m)), cy = static_cast<int64_t>(std::floor(T.y_m / cell_m));
    const CellBounds clip{cx - half, cy - half, cx + half, cy + half};
    SparsePatch want, got;
    EXPECT_TRUE(baseline->warpSparse(in.model, T, clip, cell_m, want).ok());
    EXPECT_TRUE(tested->warpSparse(in.model, T, clip, cell_m, got).ok());
    EXPECT_EQ(got.runs.size(), want.runs.size()) << "input " << n;
    EXPECT_EQ(got.values.size(), want.values.size()) << "input " << n;
    if (got.runs.size() != want.runs.size() || got.values.size() != want.values.size()) continue;
    const double v_max = MaxAbs(in.model);
    const double rho_max = half_m * M_SQRT2 + cell_m;
    for (size_t r = 0; r < want.runs.size(); ++r) {
      const CellRun& w = want.runs[r];
      const CellRun& g = got.runs[r];
      EXPECT_TRUE(w.iy == g.iy && w.x0 == g.x0 && w.x1 == g.x1 && w.offset == g.offset) << "input " << n << " run " << r;
      for (int64_t k = 0; k < w.x1 - w.x0; ++k) {
        const float wv = want.values[w.offset + static_cast<size_t>(k)], gv = got.values[g.offset + static_cast<size_t>(k)];
        const double d = std::abs(static_cast<double>(wv) - gv), bound = Bound(rho_max, cell_m, v_max, wv);
        ++a.cells;
        a.differing += wv != gv;
        a.worst_over_bound = std::max(a.worst_over_bound, d / bound);
        if (d > bound) {
          ADD_FAILURE() << "input " << n << " cell (" << w.x0 + k << ", " << w.iy << "): baseline " << wv << ", "
                        << cpu::SimdLevelName(level) << " " << gv << " (bound " << bound << ")";
          return a;
        }
      }
    }
  }
  std::printf("%s: %lld cells, %lld not bit for bit, worst %.3g of the bound\n",
              std::string(cpu::SimdLevelName(level)).c_str(), static_cast<long long>(a.cells),
              static_cast<long long>(a.differing), a.worst_over_bound);
  return a;
}

class CpuWarpSimd : public ::testing::TestWithParam<SimdLevel> {
 protected:
  void SetUp() override {
    if (!cpu::SimdLevelSupported(GetParam()))
      GTEST_SKIP() << "this CPU does not run " << cpu::SimdLevelName(GetParam());
  }
  // The vector levels compute far cells' edge distances another way than the
  // baseline: bit-for-bit agreement on many far cells would mean their kernels did not run.
  void ExpectTheLevelsOwnKernels(const Agreement& a) const {
    if (GetParam() == SimdLevel::kSse2) {
      EXPECT_EQ(a.differing, 0);
    } else {
      EXPECT_GT(a.differing, 0) << "the " << cpu::SimdLevelName(GetParam()) << " kernels did not run";
    }
  }
};

TEST_P(CpuWarpSimd, RealScansGiveTheBaselinesCells) {
  const std::string path = testing::CsailLogPath();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "needs " << path;
  auto reader = CarmenLogReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.error().ToString();
  std::vector<Input> inputs;
  while (inputs.size() < 30) {
    std::optional<CarmenScan> s = reader->nextScan();
    ASSERT_TRUE(s.has_value());
    auto model = BuildDiracModel(s->scan, DiracModelOptions{});
    if (!model) continue;
    inputs.push_back({std::move(*model), s->scan.T_world_vehicle * s->scan.T_vehicle_sensor});
  }
  const Agreement a = ExpectSameCells(GetParam(), inputs, 30.0, 0.05);
  EXPECT_GT(a.cells, 100000);
  ExpectTheLevelsOwnKernels(a);
}

TEST_P(CpuWarpSimd, LongRangeSimulatedScansGiveTheBaselinesCells) {
  // The simulated car park (the fusion benchmark's scans): beams out to tens of metres,
  // where the far kernel's distance error is largest.
  static const SimWorld world = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  std::vector<Input> inputs;
  for (int corner = 0; corner < 4; ++corner) {
    SimulatedLaserOptions lo;
    lo.seed = 7 + static_cast<uint64_t>(corner);
    SimulatedLaser laser(world, lo, CornerMounts()[static_cast<size_t>(corner)]);
    for (int k = 0; k < 3; ++k) {
      const LaserScan scan = laser.scan(path.at(1.7 * k + 0.3 * corner), 1.7 * k);
      auto model = BuildDiracModel(scan, DiracModelOptions{});
      ASSERT_TRUE(model.ok()) << model.error().ToString();
      inputs.push_back({std::move(*model), scan.T_world_vehicle * scan.T_vehicle_sensor});
    }
  }
  const Agreement a = ExpectSameCells(GetParam(), inputs, 85.0, 0.05);
  EXPECT_GT(a.cells, 200000);
  ExpectTheLevelsOwnKernels(a);
}

// Random values in every cell (not a Dirac model's runs), seeded.
PolarModel RandomModel(const BeamGeometry& beams, const RadialGeometry& radial, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> value(-4.0f, 4.0f);
  std::uniform_int_distribution<int> length(0, radial.cell_count);
  PolarModel m(beams, radial);
  for (int b = 0; b < beams.beam_count; ++b) {
    const int n = length(rng);  // some beams end early, some are empty
    for (int i = 0; i < n; ++i) m.at(b, i) = value(rng);
  }
  return m;
}

std::vector<Input> AtPoses(const PolarModel& m, uint32_t seed, int count) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-3.0, 3.0), yaw(-M_PI, M_PI);
  std::vector<Input> inputs;
  for (int k = 0; k < count; ++k) inputs.push_back({m, Pose2{offset(rng), offset(rng), yaw(rng)}});
  return inputs;
}

TEST_P(CpuWarpSimd, FullTurnScannerGivesTheBaselinesCells) {
  constexpr uint32_t kSeed = 20261224;
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  const PolarModel m = RandomModel({-M_PI, M_PI / 180, 360, M_PI / 180}, {0.1, 0.05, 240}, kSeed);
  ExpectTheLevelsOwnKernels(ExpectSameCells(GetParam(), AtPoses(m, kSeed + 1, 6), 13.0, 0.05));
}

TEST_P(CpuWarpSimd, NarrowBeamsWithGapsGiveTheBaselinesCells) {
  // 270° in 1° slots with 0.6° footprints (the edges are not the slot boundaries), and
  // a grid cell finer than the radial one.
  constexpr uint32_t kSeed = 424242;
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  const PolarModel m = RandomModel({-0.75 * M_PI, M_PI / 180, 271, 0.6 * M_PI / 180}, {0.0, 0.04, 300}, kSeed);
  ExpectTheLevelsOwnKernels(ExpectSameCells(GetParam(), AtPoses(m, kSeed + 1, 6), 12.5, 0.03));
}

TEST_P(CpuWarpSimd, SyntheticScanMatchesTheExactOverlay) {
  // The warp's target (docs/warp.md): mean <= 0.05, max <= 5 against the exact overlay.
  const PolarModel m = testing::SyntheticScan();
  const Pose2 pose{-12.34, -4.71, 0.7};
  const int64_t cx = static_cast<int64_t>(std::floor(pose.x_m / 0.05)), cy = static_cast<int64_t>(std::floor(pose.y_m / 0.05));
  GridPatch got = Patch(cx - 200, cy - 200, cx + 200, cy + 200, 0.05), exact = got;
  ASSERT_TRUE(Make(GetParam())->warp(m, pose, got).ok());
  ASSERT_TRUE(ExactOverlayWarp().warp(m, pose, exact).ok());
  const testing::Diff d = Compare(got, exact);
  EXPECT_LE(d.mean, 0.05);
  EXPECT_LE(d.max, 5.0);
}

INSTANTIATE_TEST_SUITE_P(Levels, CpuWarpSimd,
                         ::testing::Values(SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512),
                         [](const ::testing::TestParamInfo<SimdLevel>& info) {
                           return std::string(cpu::SimdLevelName(info.param));
                         });

TEST(SimdLevel, NamesRoundTrip) {
  for (const SimdLevel l : {SimdLevel::kBest, SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512})
    EXPECT_EQ(cpu::ParseSimdLevel(cpu::SimdLevelName(l)), l);
  EXPECT_FALSE(cpu::ParseSimdLevel("avx1024").has_value());
  EXPECT_NE(cpu::ResolveSimdLevel(SimdLevel::kBest), SimdLevel::kBest);
  EXPECT_TRUE(cpu::SimdLevelSupported(cpu::ResolveSimdLevel(SimdLevel::kBest)));
}

TEST(SimdLevel, ALevelThisCpuLacksIsRefused) {
  for (const SimdLevel l : {SimdLevel::kAvx2, SimdLevel::kAvx512}) {
    if (cpu::SimdLevelSupported(l)) continue;
    CpuWarpOptions o;
    o.simd = l;
    const Status s = o.validate();
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().kind, ErrorKind::kEnvironment);
    return;
  }
  GTEST_SKIP() << "this CPU runs every level";
}

}  // namespace
}  // namespace tessera
