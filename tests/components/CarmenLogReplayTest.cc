// RunCarmenLogReplay (components/CarmenLogReplay.h): skipping, max_scans, pacing.
#include "components/CarmenLogReplay.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "components/CarmenTestSupport.h"
#include "components/FakeSensorModelSink.h"
#include "support/TempDir.h"

namespace tessera {
namespace {

LaserModelBuilder DiracBuilder() {
  auto b = LaserModelBuilder::Create({});
  return std::move(*b);
}

using namespace carmen_test;  // NOLINT(google-build-using-namespace): test helpers

std::string FiveScans() {
  std::string text;
  for (int i = 0; i < 5; ++i) text += FlaserN(181, "1.5", std::to_string(10 + i) + ".25") + "\n";
  return text;
}

TEST(CarmenLogReplay, SkipsThenPublishesUpToMaxScans) {
  TempLog log(FiveScans(), Compression::kGzip);
  FakeSensorModelSink sink;
  LaserPipeline p("log0", DiracBuilder(), sink);
  CarmenLogReplayOptions o;
  o.log_path = log.path();
  o.replay = ReplayMode::kFast;
  o.skip_scans = 1;
  o.max_scans = 3;
  std::stop_source stop;
  ASSERT_TRUE(RunCarmenLogReplay(o, p, stop.get_token()).ok());
  EXPECT_EQ(sink.samples.size(), 3u);
  EXPECT_EQ(sink.sleeps, 0);  // fast and uncapped: paced by the writer only
}

TEST(CarmenLogReplay, RecordedReplayWaitsForEachScansStamp) {
  TempLog log(FiveScans(), Compression::kPlain);
  FakeSensorModelSink sink;
  LaserPipeline p("log0", DiracBuilder(), sink);
  CarmenLogReplayOptions o;
  o.log_path = log.path();
  const auto before = std::chrono::steady_clock::now();
  std::stop_source stop;
  ASSERT_TRUE(RunCarmenLogReplay(o, p, stop.get_token()).ok());
  EXPECT_EQ(sink.samples.size(), 5u);
  EXPECT_EQ(sink.sleeps, 5);
  // The last scan is 4 s after the first.
  EXPECT_GE(sink.last_wake - before, std::chrono::seconds(4));
}

TEST(CarmenLogReplay, AMissingLogIsAnError) {
  FakeSensorModelSink sink;
  LaserPipeline p("log0", DiracBuilder(), sink);
  CarmenLogReplayOptions o;
  o.log_path = "/nonexistent/carmen.log";
  std::stop_source stop;
  const Status s = RunCarmenLogReplay(o, p, stop.get_token());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kIo);
}


TEST(CarmenLogReplay, AStopDuringALongLineStopsTheReadPromptly) {
  // 8 GiB with no newline (sparse: no disk used): one line far over the line limit,
  // which the reader skips without keeping it. A stop request must end the read
  // within a fraction of a second, not when the line (the file) ends.
  TempDir dir;
  const std::string path = dir.sparse("endless.log", int64_t{8} << 30);
  FakeSensorModelSink sink;
  LaserPipeline p("log0", DiracBuilder(), sink);
  CarmenLogReplayOptions o;
  o.log_path = path;
  o.replay = ReplayMode::kFast;
  std::stop_source stop;
  std::thread stopper([&stop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop.request_stop();
  });
  const auto before = std::chrono::steady_clock::now();
  const Status s = RunCarmenLogReplay(o, p, stop.get_token());
  const auto took = std::chrono::steady_clock::now() - before;
  stopper.join();
  EXPECT_TRUE(s.ok()) << s.error().ToString();
  EXPECT_LT(took, std::chrono::milliseconds(1500));
  EXPECT_EQ(sink.samples.size(), 0u);
}

TEST(CarmenLogReplay, BeamsBeyondTheModelAreNoReturnAndTheScanIsKept) {
  // A ROBOTLASER1 declaring a 95 m maximum and a 90 m return: beyond the 81.91 m the
  // general model represents. The scan is published; the 90 m return becomes no return
  // at the model's limit (the beam was free at least that far), and is counted.
  const std::string line = RobotLaser("4 1.0 90.0 2.0 95.0", "0", "0 0 0", "0 0 0", "95") + "\n";
  TempLog log(line + line, Compression::kPlain);
  LaserModelOptions mo;
  mo.elementary = "gaussian";
  auto b = LaserModelBuilder::Create(mo);
  ASSERT_TRUE(b.ok()) << b.error().ToString();
  FakeSensorModelSink sink;
  LaserPipeline p("log0", std::move(*b), sink);
  CarmenLogReplayOptions o;
  o.log_path = log.path();
  o.replay = ReplayMode::kFast;
  // Readings from 81.80 m up are SICK overflow codes by the known-code rule; this
  // sensor's own rule says 95 m.
  o.reader.no_return_rule = NoReturnRule::kAtOrAbove;
  o.reader.no_return_at_or_above_m = 95.0;
  std::stop_source stop;
  ASSERT_TRUE(RunCarmenLogReplay(o, p, stop.get_token()).ok());
  EXPECT_EQ(sink.samples.size(), 2u);
  const LaserCounters c = p.counters();
  EXPECT_EQ(c.scans_rejected, 0u);
  EXPECT_EQ(c.beams_no_return, 4u);     // the 95 m codes and the 90 m returns
  EXPECT_EQ(c.beams_beyond_model, 2u);  // the 90 m returns
}

}  // namespace
}  // namespace tessera
