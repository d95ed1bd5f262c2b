// `tessera fusion --backend gl` as fusion runs it: the grid around the sensors kept on
// the GPU (fusion/GridFuser.h, GridResidence::kBackend), fed by real processes over
// DDS. Two lasers replay the Intel lab log (30 scans each, as two sensors), lossless
// (a fast replay waits for fusion: every scan gets in however slow fusion is, under a
// sanitizer too): every model fused on the GPU, nothing dropped or rejected, the stats
// JSON saying where the grid lived; and the same with `--gl-grid host`. Skipped (or
// failed where GL is required, support/GlRequired.h) without an EGL device.
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/GlRequired.h"

namespace tessera {
namespace {

// At 3 Hz a laser each: two models every 333 ms, which fusion on llvmpipe keeps up with
// even under TSan (about 130 ms a model there), so no backlog is left for the laser's
// bounded wait for acknowledgements at exit (5 s) to cut short.
constexpr int kScans = 30;

class FusionGlResident : public IntegrationTest {
 protected:
  FusionGlResident() : IntegrationTest("fusion-gl-resident", IntelLabLog()) {}
  // Fusion with `grid` ("gpu" or "host"), two lasers, then fusion's counters at exit.
  nlohmann::json Run(const std::string& grid) {
    const std::string stats = (dir_ / ("stats-" + grid + ".json")).string();
    TesseraProcess fusion("fusion-" + grid,
                          {"fusion", "--backend", "gl", "--gl-grid", grid, "--overflow", "back-pressure", "--domain",
                           domain_, "--stats-json", stats},
                          dir_);
    std::vector<std::unique_ptr<TesseraProcess>> lasers;
    for (const std::string id : {"a", "b"})
      lasers.push_back(std::make_unique<TesseraProcess>(
          "laser-" + grid + "-" + id,
          std::vector<std::string>{"laser", "--source", "log", "--log", IntelLabLog(), "--replay", "fast",
                                   "--replay-max-hz", "3", "--sensor-id", "intel-" + id, "--max-scans",
                                   std::to_string(kScans), "--domain", domain_},
          dir_));
    for (auto& l : lasers) EXPECT_EQ(l->waitExit(120.0), 0) << l->err();
    const int status = fusion.stop();
    err_ = fusion.err();
    // Fusion refuses to start without a GL context; that is this machine's, not the test's, failure.
    no_gl_ = status != 0 && err_.find("EGL") != std::string::npos;
    if (no_gl_) return {};
    EXPECT_EQ(status, 0) << err_;
    std::ifstream in(stats);
    if (!in) {
      ADD_FAILURE() << "fusion wrote no stats; stderr:\n" << err_;
      return {};
    }
    return nlohmann::json::parse(in);
  }
  bool no_gl_ = false;
  std::string err_;
};

TEST_F(FusionGlResident, EveryScanOfTwoLasersIsFusedOnTheGpuGrid) {
  const nlohmann::json j = Run("gpu");
  if (no_gl_) TESSERA_GL_UNAVAILABLE("tessera fusion --backend gl found no GL context: " << err_);
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["backend"], "gl");
  EXPECT_EQ(j["grid"]["residence"], "backend") << j["grid"].dump();
  EXPECT_EQ(j["fused"], 2 * kScans) << j.dump(1);
  EXPECT_EQ(j["dropped"], 0);
  EXPECT_EQ(j["rejected"], 0);
  EXPECT_EQ(j["grid"]["batch_failures"], 0);
  EXPECT_EQ(j["grid"]["resident_models"].get<uint64_t>() + j["grid"]["host_fallbacks"].get<uint64_t>(),
            static_cast<uint64_t>(2 * kScans))
      << j["grid"].dump();
  EXPECT_GT(j["grid"]["resident_models"].get<uint64_t>(), 0u) << j["grid"].dump();
  EXPECT_GT(j["chunks_resident"].get<uint64_t>(), 0u);
  EXPECT_NE(err_.find("the grid around the sensors kept there"), std::string::npos) << err_;
  // The log says which device and batch kernel fusion runs on.
  EXPECT_NE(err_.find("GL_RENDERER "), std::string::npos) << err_;
  EXPECT_TRUE(err_.find("batches: one compute dispatch") != std::string::npos ||
              err_.find("batches: three fragment draws a model") != std::string::npos)
      << err_;
}

TEST_F(FusionGlResident, TheHostGridIsStillThereOnRequest) {
  const nlohmann::json j = Run("host");
  if (no_gl_) TESSERA_GL_UNAVAILABLE("tessera fusion --backend gl found no GL context: " << err_);
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["grid"]["residence"], "host");
  EXPECT_EQ(j["fused"], 2 * kScans) << j.dump(1);
  EXPECT_EQ(j["dropped"], 0);
  EXPECT_EQ(j["grid"]["resident_models"], 0);
}

}  // namespace
}  // namespace tessera
