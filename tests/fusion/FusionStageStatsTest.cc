// The fusion service's stage accounting and thread CPU (fusion/StageTimes.h), as its
// stats and the --stats-json file give them.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/Clock.h"
#include "fusion/FusionService.h"
#include "fusion/FusionStats.h"
#include "tests/fusion/NoteRecordingSink.h"
#include "fusion/SamplingWarp.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::OneBeamModel;
using testing_models::TestDecoder;
using testing_models::TestModel;

TEST(FusionStageStats, StagesCoverTheLoopsTimeAndEveryWarpIsTimed) {
  FusionServiceOptions o;
  o.fuser.cell_m = 0.5;
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  lanes.push_back(std::make_unique<SamplingWarp>());
  TestDecoder decoder;
  NoteRecordingSink sink;
  FusionService s(o, std::move(lanes), decoder, sink);
  const int64_t t0 = MonotonicClockNs();
  s.start(MonotonicClockNs());
  for (uint64_t seq = 1; seq <= 6; ++seq)
    for (const char* id : {"a", "b"}) s.accept(id, seq, WriterKey{1}, OneBeamModel(id, seq), WallClockNs(), MonotonicClockNs());
  s.lap(FusionStage::kTake);
  EXPECT_EQ(s.fuseBatch(), FusionService::kDefaultMaxBatch);
  s.publishDue(MonotonicClockNs());  // the first status and health check are due
  s.finish();
  const int64_t t1 = MonotonicClockNs();

  const FusionStats st = s.stats();
  ASSERT_EQ(st.fused, 12u);
  EXPECT_EQ(st.warp_count, 12u);
  EXPECT_GT(st.warp_ms_p50, 0.0);
  // The loop thread's laps cover start() to finish()'s end, each nanosecond once.
  EXPECT_GT(st.loop_stages.totalNs(), 0);
  EXPECT_LE(st.loop_stages.totalNs(), t1 - t0);
  for (FusionStage stage : {FusionStage::kTake, FusionStage::kAdd, FusionStage::kPublish, FusionStage::kStatus})
    EXPECT_GT(st.loop_stages.ns(stage), 0) << ToString(stage);
  EXPECT_GT(st.loop_stages.ns(FusionStage::kWarp) + st.lane_stages.ns(FusionStage::kWarp), 0);
  // The other lanes only decode and warp.
  for (FusionStage stage : kFusionStages) {
    if (stage != FusionStage::kDecode && stage != FusionStage::kWarp) {
      EXPECT_EQ(st.lane_stages.ns(stage), 0) << ToString(stage);
    }
  }
  ASSERT_TRUE(st.threads_cpu.measured);
  EXPECT_GT(st.threads_cpu.loop_ms, 0.0);
  EXPECT_GE(st.threads_cpu.lanes_ms, 0.0);
  EXPECT_GE(st.threads_cpu.process_ms, st.threads_cpu.loop_ms + st.threads_cpu.lanes_ms);

  const nlohmann::json j = ToJson(st);
  ASSERT_TRUE(j.contains("stages"));
  EXPECT_EQ(j["stages"].size(), kFusionStageCount);
  for (FusionStage stage : kFusionStages) {
    const nlohmann::json& e = j["stages"][std::string(ToString(stage))];
    const double total = e["total_ms"].get<double>();
    EXPECT_DOUBLE_EQ(total, e["loop_ms"].get<double>() + e["lanes_ms"].get<double>());
    EXPECT_NEAR(e["per_model_us"].get<double>(), total * 1e3 / 12.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(j["stages_busy_ms"]["loop"].get<double>(), st.loop_stages.busyNs() * 1e-6);
  EXPECT_DOUBLE_EQ(j["threads_cpu_ms"]["process"].get<double>(), st.threads_cpu.process_ms);
  EXPECT_DOUBLE_EQ(j["threads_cpu_ms"]["other"].get<double>(), st.threads_cpu.otherMs());
  EXPECT_TRUE(j["threads_cpu_ms"]["measured"].get<bool>());
  EXPECT_EQ(j["warp_ms"]["count"].get<uint64_t>(), 12u);
}

}  // namespace
}  // namespace tessera
