// RunCarmenLogReplay (components/CarmenLogReplay.h): skipping, max_scans, pacing.
#include "components/CarmenLogReplay.h"

#include <gtest/gtest.h>

#include "components/CarmenTestSupport.h"
#include "components/FakeSensorModelSink.h"

namespace tessera {
namespace {

LaserModelBuilder Dirac() {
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
  LaserPipeline p("log0", Dirac(), sink);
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
  LaserPipeline p("log0", Dirac(), sink);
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
  LaserPipeline p("log0", Dirac(), sink);
  CarmenLogReplayOptions o;
  o.log_path = "/nonexistent/carmen.log";
  std::stop_source stop;
  const Status s = RunCarmenLogReplay(o, p, stop.get_token());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kIo);
}

}  // namespace
}  // namespace tessera
