// `bench wavelet --method exhaustive` and `--compare-algorithms` (bench/WaveletBenchmark.h):
// Algorithm 1's map is the unclamped dense sum, Algorithm 2's the clamped fusion, both
// timed on the same scans of a small synthetic CARMEN log.
#include "bench/WaveletBenchmark.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "support/RoomRange.h"

namespace tessera {
namespace {

constexpr double kCell = 0.05;
constexpr int kBeams = 181;
constexpr int kScans = 12;
constexpr double kMaxRangeM = 8.0;
// Algorithm 1 is linear: the map equals the dense sum within float rounding. Twelve
// scans of the same room sum to about +-200 at most (ulp(200) = 1.5e-5), and the tree
// carries a few ulps per level it reconstructs through.
constexpr double kLinearTolerance = 2e-4;
// Algorithm 2 snaps values within 2e-6 * clamp of a bound onto it (docs/wavelet.md).
constexpr double kClampedTolerance = 2e-6 * 7.0 + 1e-5;

// A robot driving along the room's x axis and turning: every cell near its path is
// seen by many scans, so the unclamped sums pass the clamp (+-7) by far (twelve
// empty updates of -5.46 or -3.4 each) and a clamped reference would not match.
class WaveletBenchmarkLog : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = std::filesystem::temp_directory_path() / ("wavelet_bench_" + std::to_string(getpid()) + ".log");
    std::ofstream f(path_);
    const double increment = M_PI / (kBeams - 1);
    for (int k = 0; k < kScans; ++k) {
      const double x = -1.5 + 0.25 * k, y = 0.1 * std::sin(k), yaw = 0.2 * k;
      f << "FLASER " << kBeams;
      for (int b = 0; b < kBeams; ++b) f << ' ' << RoomRange(x, y, yaw - M_PI / 2 + b * increment, kMaxRangeM);
      char pose[128];
      std::snprintf(pose, sizeof pose, " %.6f %.6f %.6f", x, y, yaw);
      f << pose << pose << ' ' << 1000.0 + 0.1 * k << " host " << 1000.0 + 0.1 * k << '\n';
    }
  }
  void TearDown() override { std::filesystem::remove(path_); }

  WaveletBenchmarkOptions Options(WaveletInsertMethod method, WaveletScanModel model) const {
    WaveletBenchmarkOptions o;
    o.log_path = path_.string();
    o.cell_m = kCell;
    o.method = method;
    o.model = model;
    return o;
  }

  std::filesystem::path path_;
};

TEST_F(WaveletBenchmarkLog, ExhaustiveMapIsTheUnclampedDenseSum) {
  for (WaveletScanModel model : {WaveletScanModel::kDirac, WaveletScanModel::kPaperConstant}) {
    auto r = RunWaveletBenchmark(Options(WaveletInsertMethod::kExhaustive, model));
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    EXPECT_EQ(r->scans, kScans);
    EXPECT_LE(r->max_abs_diff, kLinearTolerance);
    EXPECT_EQ(r->observed_mismatch, 0);
    EXPECT_GT(r->observed_cells, 0);
    EXPECT_GT(r->insert_ms_median, 0.0);
    EXPECT_GT(r->bytes_wavelet, 0);
    EXPECT_GT(r->raster_cells_evaluated, 0);
    EXPECT_EQ(r->raster_lazy_stops, 0);  // Algorithm 1 has no lazy stop
    EXPECT_EQ(r->algorithm1_ms_median, 0.0);  // no comparison asked for
  }
}

TEST_F(WaveletBenchmarkLog, ComparesBothAlgorithmsOnTheSameScans) {
  for (WaveletInsertMethod method : {WaveletInsertMethod::kLazy, WaveletInsertMethod::kExhaustive}) {
    WaveletBenchmarkOptions o = Options(method, WaveletScanModel::kPaperConstant);
    o.compare_algorithms = true;
    auto r = RunWaveletBenchmark(o);
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    EXPECT_GT(r->algorithm1_ms_median, 0.0);
    EXPECT_GT(r->algorithm2_ms_median, 0.0);
    EXPECT_GT(r->algorithm2_speedup, 0.0);
    EXPECT_DOUBLE_EQ(r->algorithm2_speedup, r->algorithm1_ms_median / r->algorithm2_ms_median);
    EXPECT_LE(r->algorithm1_max_abs_diff, kLinearTolerance);
    EXPECT_LE(r->algorithm2_max_abs_diff, kClampedTolerance);
    // The main map is the method's own.
    const bool linear = method == WaveletInsertMethod::kExhaustive;
    EXPECT_EQ(r->max_abs_diff, linear ? r->algorithm1_max_abs_diff : r->algorithm2_max_abs_diff);
    EXPECT_EQ(r->insert_ms_median, linear ? r->algorithm1_ms_median : r->algorithm2_ms_median);
    EXPECT_GT(r->algorithm2_cells_evaluated, 0);
    // The lazy stops on the saturated free space of the room (paper 001 fig. 7(a)).
    EXPECT_LT(r->algorithm2_cells_evaluated, r->algorithm1_cells_evaluated);
  }
}

TEST_F(WaveletBenchmarkLog, RefusesTheComparisonWithoutARasterization) {
  for (WaveletInsertMethod method : {WaveletInsertMethod::kPatch, WaveletInsertMethod::kFuse}) {
    WaveletBenchmarkOptions o = Options(method, WaveletScanModel::kDirac);
    o.compare_algorithms = true;
    auto r = RunWaveletBenchmark(o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(r.error().message.find("--compare-algorithms"), std::string::npos) << r.error().message;
  }
}

}  // namespace
}  // namespace tessera
