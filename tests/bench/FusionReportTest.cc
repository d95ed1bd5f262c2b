// `tessera bench fusion`'s result from its measurements and fusion's stats file, and
// the JSON it writes (bench/FusionReport.h): every field the results are checked by.
#include "bench/FusionReport.h"

#include <gtest/gtest.h>

#include <string>

namespace tessera {
namespace {

nlohmann::json FusionStatsFile() {
  return nlohmann::json::parse(R"({
    "received": 950, "fused": 900, "dropped": 30, "rejected": 5, "lanes": 2,
    "latency_ms": {"p50": 4.0, "p99": 20.0, "count": 900},
    "warp_ms": {"p50": 1.25, "p99": 3.0, "count": 900},
    "threads_cpu_ms": {"measured": true, "loop": 900.0, "lanes": 700.0, "other": 200.0, "process": 1800.0},
    "stages": {"warp": {"total_ms": 1125.0, "per_model_us": 1250.0, "loop_ms": 500.0, "lanes_ms": 625.0}},
    "backend": "gl", "grid": {"residence": "backend", "resident_models": 880, "host_fallbacks": 20}
  })");
}

FusionRunMeasurements Measured() {
  FusionRunMeasurements m;
  m.sensors = 50;
  m.write_attempts = 1000;
  m.write_failures = 10;
  m.publishing_s = 2.2;  // longer than the nominal 2 s: the writes that blocked
  m.status_span_s = 2.0;
  m.status_fused = 880;
  m.fusion_cpu_s = 1.1;
  m.publishers_cpu_s = 0.22;
  m.fusion_rss_mb = 120.0;
  return m;
}

TEST(FusionReport, OfferedIsTheRateOfSuccessfulWritesOverTheActualWindow) {
  const FusionBenchmarkResult r = SummariseFusionRun(Measured(), FusionStatsFile());
  EXPECT_EQ(r.written, 990u);
  EXPECT_DOUBLE_EQ(r.offered_per_s, 990 / 2.2);
  EXPECT_DOUBLE_EQ(r.fused_per_s, 440.0);
  EXPECT_DOUBLE_EQ(r.cpu_percent, 50.0);
  EXPECT_DOUBLE_EQ(r.publishers_cpu_percent, 10.0);
}

TEST(FusionReport, EveryModelWrittenIsFusedDroppedRejectedOrInFlight) {
  const FusionBenchmarkResult r = SummariseFusionRun(Measured(), FusionStatsFile());
  EXPECT_EQ(r.dropped, 40u);  // fusion's 30 queue drops and the 10 failed writes
  EXPECT_EQ(r.fused, 900u);
  EXPECT_EQ(r.rejected, 5u);
  EXPECT_EQ(r.in_flight_end, 990 - 900 - 30 - 5);
  EXPECT_EQ(static_cast<int64_t>(r.fused + (r.dropped - r.write_failures) + r.rejected) + r.in_flight_end,
            static_cast<int64_t>(r.written));
}

TEST(FusionReport, FusionsOwnFiguresComeFromItsStats) {
  const FusionBenchmarkResult r = SummariseFusionRun(Measured(), FusionStatsFile());
  EXPECT_DOUBLE_EQ(r.fusion_cpu_ms_per_model, 2.0);  // 1800 ms of process CPU / 900 fused
  EXPECT_DOUBLE_EQ(r.warp_ms_median, 1.25);
  EXPECT_EQ(r.stages["warp"]["per_model_us"].get<double>(), 1250.0);
  EXPECT_EQ(r.threads_cpu_ms["other"].get<double>(), 200.0);
  EXPECT_EQ(r.fusion_lanes, 2);
}

TEST(FusionReport, AStatsFileWithoutTheNewFiguresReadsZero) {
  const FusionBenchmarkResult r = SummariseFusionRun(Measured(), nlohmann::json::parse(R"({"fused": 10})"));
  EXPECT_EQ(r.fusion_cpu_ms_per_model, 0.0);
  EXPECT_EQ(r.warp_ms_median, 0.0);
  EXPECT_TRUE(r.stages.is_object() && r.stages.empty());
  EXPECT_EQ(r.dropped, 10u);
}

TEST(FusionReport, TheJsonKeepsItsFieldsInOrderAndAddsTheNewOnes) {
  const nlohmann::ordered_json j = FusionReportJson(SummariseFusionRun(Measured(), FusionStatsFile()));
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  const std::vector<std::string> expected = {
      "sensors",  "offered_per_s", "fused_per_s",   "dropped", "latency_ms",   "cpu_percent",
      "rss_mb",   "publishers_cpu_percent",         "fusion_lanes",           "cpu_simd",               "written",
      "write_failures", "fused",   "rejected",      "in_flight_end",          "fusion_cpu_ms_per_model",
      "warp_ms_median", "stages",  "threads_cpu_ms", "vehicles", "shards", "super_tile_study",
      "backend",        "grid"};
  EXPECT_EQ(keys, expected);
  EXPECT_DOUBLE_EQ(j["offered_per_s"].get<double>(), 990 / 2.2);
  EXPECT_EQ(j["written"].get<uint64_t>(), 990u);
  EXPECT_EQ(j["write_failures"].get<uint64_t>(), 10u);
  EXPECT_EQ(j["fused"].get<uint64_t>(), 900u);
  EXPECT_EQ(j["rejected"].get<uint64_t>(), 5u);
  EXPECT_EQ(j["in_flight_end"].get<int64_t>(), 55);
  EXPECT_DOUBLE_EQ(j["fusion_cpu_ms_per_model"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["warp_ms_median"].get<double>(), 1.25);
  EXPECT_EQ(j["stages"]["warp"]["total_ms"].get<double>(), 1125.0);
  EXPECT_EQ(j["threads_cpu_ms"]["process"].get<double>(), 1800.0);
  EXPECT_EQ(j["latency_ms"]["p99"].get<double>(), 20.0);
  EXPECT_EQ(j["dropped"].get<uint64_t>(), 40u);
  EXPECT_EQ(j["backend"], "gl");  // fusion's own, copied
  EXPECT_EQ(j["grid"]["residence"], "backend");
  EXPECT_EQ(j["grid"]["host_fallbacks"], 20);
}

// Sharded, a model skipped as foreign is neither in DDS nor lost; each shard's figures
// go under "shards", in the order of the fields.
TEST(FusionReport, ForeignModelsAreAccountedForAndEachShardIsReported) {
  nlohmann::json stats = FusionStatsFile();
  stats["received_foreign"] = 20;
  FusionBenchmarkResult r = SummariseFusionRun(Measured(), stats);
  EXPECT_EQ(r.in_flight_end, 35);  // 990 written - 900 fused - 30 drops - 5 rejected - 20 foreign
  FusionShardResult shard;
  shard.shard = 1;
  shard.foreign_share = 0.25;
  shard.filtered_received_share = 0.75;
  shard.delivery = "shard-filtered";
  shard.received_share = 0.8;
  r.shards = {FusionShardResult{}, shard};
  const nlohmann::ordered_json j = FusionReportJson(r);
  ASSERT_EQ(j["shards"].size(), 2u);
  std::vector<std::string> keys;
  for (const auto& [k, v] : j["shards"][1].items()) keys.push_back(k);
  const std::vector<std::string> expected = {"shard",        "received_per_s",         "fused_per_s",
                                             "cpu_ms_per_model", "foreign_share", "cells_warped_per_model",
                                             "delivery",         "received_share", "filtered"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(j["shards"][1]["shard"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(j["shards"][1]["foreign_share"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(j["shards"][1]["filtered"]["received_share"].get<double>(), 0.75);
  EXPECT_EQ(j["shards"][1]["delivery"], "shard-filtered");
  EXPECT_DOUBLE_EQ(j["shards"][1]["received_share"].get<double>(), 0.8);
  EXPECT_TRUE(j["super_tile_study"].is_null());
}

}  // namespace
}  // namespace tessera
