// `bench warp --batch N` (bench/ResidentBatchBenchmark.h, bench/WarpReport.h): the gl
// kinds' batches into the grid kept on the GPU, every row's per_model_ms, and the JSON
// names the issue gives (batch, per_model_ms), on a small synthetic CARMEN log.
#include "bench/ResidentBatchBenchmark.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "bench/RemapComparator.h"
#include "bench/WarpBenchmark.h"
#include "bench/WarpReport.h"
#include "fusion/EglContext.h"
#include "support/GlRequired.h"
#include "support/RoomRange.h"

namespace tessera {
namespace {

constexpr int kBeams = 181;
constexpr int kScans = 25;  // two batches of 10 and a last, untimed, 5

class ResidentBatchLog : public ::testing::Test {
 protected:
  // One context held for the whole suite: the benchmark makes and drops contexts of
  // its own, and the display they share is then not initialised and terminated again
  // for each.
  static void SetUpTestSuite() {
    auto context = EglContext::Create({});
    if (!context) return;  // each test reports GL missing itself
    held_ = std::move(*context).release();
  }
  static void TearDownTestSuite() {
    delete held_;
    held_ = nullptr;
  }
  static EglContext* held_;

  void SetUp() override {
    path_ = std::filesystem::temp_directory_path() / ("resident_batch_" + std::to_string(getpid()) + ".log");
    std::ofstream f(path_);
    const double increment = M_PI / (kBeams - 1);
    for (int k = 0; k < kScans; ++k) {
      // Along the room's x axis, far enough that the grid is placed again once.
      const double x = -1.5 + 0.16 * k, y = 0.1 * std::sin(k), yaw = 0.2 * k;
      f << "FLASER " << kBeams;
      for (int b = 0; b < kBeams; ++b) f << ' ' << RoomRange(x, y, yaw - M_PI / 2 + b * increment, 8.0);
      char pose[128];
      std::snprintf(pose, sizeof pose, " %.6f %.6f %.6f", x, y, yaw);
      f << pose << pose << ' ' << 1000.0 + 0.1 * k << " host " << 1000.0 + 0.1 * k << '\n';
    }
  }
  void TearDown() override { std::filesystem::remove(path_); }

  WarpBenchmarkOptions Options(int batch) const {
    WarpBenchmarkOptions o;
    o.log_path = path_.string();
    o.scans = kScans;
    o.width_m = 6.0;  // 120 x 60 cells: scan 10, the second batch's first, is 1.6 m on, past a quarter
    o.height_m = 3.0;
    o.batch = batch;
    return o;
  }

  std::filesystem::path path_;
};

EglContext* ResidentBatchLog::held_ = nullptr;

TEST_F(ResidentBatchLog, GlBatchesAreTimedAndReadBackTheirChunks) {
  for (auto [kind, clamp] : {std::pair{WarpBackendKind::kGl, GlGridClamp::kPerModel},
                             std::pair{WarpBackendKind::kGl, GlGridClamp::kNone},
                             std::pair{WarpBackendKind::kGlTexture, GlGridClamp::kPerModel}}) {
    SCOPED_TRACE(std::string(ToString(kind)) + (clamp == GlGridClamp::kNone ? " unclamped" : " clamped"));
    auto r = RunResidentBatches(Options(10), kind, clamp);
    if (!r && r.error().kind == ErrorKind::kEnvironment) TESSERA_GL_UNAVAILABLE(r.error().ToString());
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    EXPECT_EQ(r->batches, 2);
    EXPECT_GT(r->per_model_ms, 0.0);
    EXPECT_GT(r->cpu_ms_per_model, 0.0);
    // 120 x 60 cells span 2 x 1 chunks at least, 3 x 2 at most; each scan touches most.
    EXPECT_GE(r->chunks_per_batch_mean, 2.0);
    EXPECT_LE(r->chunks_per_batch_mean, 6.0);
    EXPECT_EQ(r->grid_placements, 2);  // the first, and for the second batch
  }
}

TEST_F(ResidentBatchLog, RefusesWhatKeepsNoGridOnTheGpuAndBadBatches) {
  EXPECT_EQ(RunResidentBatches(Options(10), WarpBackendKind::kCpu).error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(RunResidentBatches(Options(0), WarpBackendKind::kGl).error().kind, ErrorKind::kInvalidArgument);
  auto o = Options(kScans + 1);  // more than --scans
  EXPECT_FALSE(o.validate().ok());
  o.batch = -1;
  EXPECT_FALSE(o.validate().ok());
  auto missing = Options(10);
  missing.log_path = "/nonexistent/log";
  auto r = RunResidentBatches(missing, WarpBackendKind::kGl);
  ASSERT_FALSE(r.ok());
  // GL starts first; without it the error is the environment's.
  EXPECT_TRUE(r.error().kind == ErrorKind::kInvalidArgument || r.error().kind == ErrorKind::kEnvironment);
}

// Every row gets batch and per_model_ms in the JSON with --batch, none without.
TEST_F(ResidentBatchLog, EveryRowReportsItsCostPerModelInBatches) {
  for (int batch : {0, 10}) {
    SCOPED_TRACE(batch);
    WarpBenchmarkOptions o = Options(batch);
    ASSERT_TRUE(ParseBackendList("cpu,gl", o).ok());
    std::vector<std::unique_ptr<WarpComparator>> comparators;
    comparators.push_back(std::make_unique<RemapComparator>(7.0f));
    auto r = RunWarpBenchmark(o, std::move(comparators));
    if (!r && r.error().kind == ErrorKind::kEnvironment) TESSERA_GL_UNAVAILABLE(r.error().ToString());
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    const nlohmann::json j = WarpReportJson(o, *r);
    ASSERT_EQ(j["results"].size(), 3u);  // cpu, gl, opencv-remap
    for (const auto& e : j["results"]) {
      SCOPED_TRACE(e["name"].get<std::string>());
      if (batch == 0) {
        EXPECT_FALSE(e.contains("batch"));
        EXPECT_FALSE(e.contains("per_model_ms"));
        continue;
      }
      EXPECT_EQ(e["batch"], batch);
      EXPECT_GT(e["per_model_ms"].get<double>(), 0.0);
      EXPECT_GT(e["per_model_ms_unclamped"].get<double>(), 0.0);
      EXPECT_EQ(e["readback_chunks_per_batch"].get<double>() > 0.0, e["name"] == "gl");
    }
  }
}

}  // namespace
}  // namespace tessera
