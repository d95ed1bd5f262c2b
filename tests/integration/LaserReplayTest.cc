// `tessera laser --replay fast --replay-max-hz F`: the cap on a fast replay
// (components/CarmenLogReplay.cc, dds/SensorModelPublisher.cc), and the values it refuses. And what a live laser says
// when fusion stops taking its models.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"

namespace tessera {
namespace {

const std::string kIntel = IntelLabLog();

class LaserReplay : public IntegrationTest {
 protected:
  LaserReplay() : IntegrationTest("laser-replay", kIntel) {}
  std::vector<std::string> Args(std::vector<std::string> extra) const {
    std::vector<std::string> a = {"laser", "--source", "log", "--log", kIntel, "--sensor-id", "cap",
                                  "--wait-match-s", "0", "--domain", domain_};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
};

// 50 scans at most 20 per second: the 50th is written no earlier than 49 / 20 =
// 2.45 s after the first, so the process lasts at least that long, on any machine
// (the pace is a sleep, which never ends early). No fusion listens: a reliable
// writer with no reader takes every sample at once, so the same replay uncapped
// takes only start-up, a 300 ms settle and building 50 models, well under the bound,
// which fails without the cap. A sanitizer build builds the models many times
// slower, which is why the cap is low: the uncapped time is printed, to show the
// bound still separates the two.
TEST_F(LaserReplay, TheMaxRateCapsAFastReplay) {
  auto timed = [&](const std::string& name, const std::string& max_hz) {
    const auto t0 = std::chrono::steady_clock::now();
    TesseraProcess laser(name, Args({"--replay", "fast", "--replay-max-hz", max_hz, "--max-scans", "50"}), dir_);
    EXPECT_EQ(laser.waitExit(60.0), 0) << laser.err();
    EXPECT_NE(laser.err().find("published 50,"), std::string::npos) << laser.err();
    return std::make_pair(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), laser.err());
  };
  const auto [uncapped_s, uncapped_err] = timed("uncapped", "0");
  const auto [capped_s, capped_err] = timed("capped", "20");
  std::printf("50 scans: %.2f s uncapped, %.2f s at most 20 scans/s\n", uncapped_s, capped_s);
  EXPECT_NE(capped_err.find("at most 20.0 scans/s"), std::string::npos) << capped_err;
  EXPECT_EQ(uncapped_err.find("at most"), std::string::npos) << uncapped_err;
  EXPECT_GE(capped_s, 49.0 / 20.0) << capped_err;
}

// A live sensor (the simulator) drops a model it cannot write, and says so on a line
// of its own with the time, so its log shows when fusion fell behind. Fusion is
// stopped (SIGSTOP: its participant lives on, matched, and acknowledges nothing),
// the laser's 16-model history fills in under 1 s at 20 Hz, and each later write
// blocks for the writer's 0.5 s and is dropped.
TEST_F(LaserReplay, ALiveLaserWhoseFusionStallsSaysWhichScansItDropped) {
  TesseraProcess fusion("stalled-fusion", {"fusion", "--domain", domain_}, dir_);
  TesseraProcess laser("live", {"laser", "--source", "sim", "--sensor-id", "live", "--rate-hz", "20", "--domain",
                                domain_},
                       dir_);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (laser.err().find("a fusion process matched; publishing") == std::string::npos &&
         std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_NE(laser.err().find("a fusion process matched; publishing"), std::string::npos) << laser.err();
  std::this_thread::sleep_for(std::chrono::seconds(1));  // publishing into a live fusion first
  ASSERT_EQ(::kill(fusion.pid(), SIGSTOP), 0);
  std::this_thread::sleep_for(std::chrono::seconds(5));
  ASSERT_EQ(::kill(fusion.pid(), SIGCONT), 0);
  EXPECT_EQ(laser.stop(), 0) << laser.err();
  const std::string err = laser.err();
  size_t lines = 0;
  for (size_t at = err.find(" dropped at "); at != std::string::npos; at = err.find(" dropped at ", at + 1)) ++lines;
  // 5 s stopped: the history is full after about 0.8 s, then one drop per 0.5 s
  // (about 8 here). At least one, for a sanitizer build that scans far slower.
  EXPECT_GE(lines, 1u) << err;
  EXPECT_NE(err.find("write timed out, the history is full of models fusion has not acknowledged"), std::string::npos)
      << err;
  EXPECT_NE(err.find("write timeouts " + std::to_string(lines) + ")"), std::string::npos)
      << "the summary counts one timeout per line: " << err;
}

TEST_F(LaserReplay, BadMaxRatesAreRefusedWithAClearError) {
  struct Case {
    std::vector<std::string> args;
    const char* message;
  };
  const Case cases[] = {
      {{"--replay", "fast", "--replay-max-hz", "-1"}, "--replay-max-hz must be a finite number >= 0"},
      {{"--replay", "fast", "--replay-max-hz", "nan"}, "--replay-max-hz must be a finite number >= 0"},
      {{"--replay", "fast", "--replay-max-hz", "inf"}, "--replay-max-hz must be a finite number >= 0"},
      {{"--replay", "recorded", "--replay-max-hz", "10"}, "--replay-max-hz applies to --source log --replay fast only"},
  };
  int i = 0;
  for (const Case& c : cases) {
    TesseraProcess laser("bad" + std::to_string(i++), Args(c.args), dir_);
    EXPECT_NE(laser.waitExit(30.0), 0) << c.args[3];
    EXPECT_NE(laser.err().find(c.message), std::string::npos) << c.args[3] << ": " << laser.err();
    EXPECT_EQ(laser.err().find("replaying"), std::string::npos) << "it started anyway: " << laser.err();
  }
}

}  // namespace
}  // namespace tessera
