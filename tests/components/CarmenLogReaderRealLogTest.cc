// CarmenLogReader over the real logs of shared/data (README §1); skipped without them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/CarmenTestSupport.h"

namespace tessera {
namespace {

using namespace carmen_test;  // NOLINT(google-build-using-namespace): test helpers

// --- Real logs (shared/data, README §1) ------------------------------------------------

struct RealLog {
  const char* path;
  int64_t scans;
  int beams;
  int64_t odom;
  int64_t params;
  double no_return_code_m;  // max_range_m of scans that have a no-return reading
  int64_t synthesised;      // -1: all
};

class RealCarmenLog : public ::testing::TestWithParam<RealLog> {};

TEST_P(RealCarmenLog, MatchesReadmeTable) {
  const RealLog& want = GetParam();
  const std::string path = std::string(TESSERA_DATA_DIR) + "/" + want.path;
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  int64_t scans = 0, synthesised = 0;
  double previous_stamp = -1.0;
  bool code_seen = false;
  while (auto s = reader.nextScan()) {
    ++scans;
    ASSERT_EQ(s->scan.geometry.beam_count, want.beams) << "line " << s->line_number;
    ASSERT_EQ(s->scan.ranges_m.size(), static_cast<size_t>(want.beams));
    ASSERT_GT(s->scan.stamp_s, previous_stamp) << "line " << s->line_number;
    previous_stamp = s->scan.stamp_s;
    synthesised += s->stamp_source == StampSource::kSynthesised ? 1 : 0;
    if (s->no_return_count > 0) {
      code_seen = true;
      EXPECT_EQ(s->scan.max_range_m, static_cast<double>(static_cast<float>(want.no_return_code_m)))
          << "line " << s->line_number;
    }
    for (float r : s->scan.ranges_m) ASSERT_LE(static_cast<double>(r), s->scan.max_range_m);
  }
  EXPECT_TRUE(code_seen);
  const CarmenStats& st = reader.stats();
  EXPECT_EQ(scans, want.scans);
  EXPECT_EQ(st.scans, want.scans);
  EXPECT_EQ(st.odom, want.odom);
  EXPECT_EQ(st.params, want.params);
  EXPECT_EQ(st.neff, want.scans);
  EXPECT_EQ(st.malformed, 0) << (reader.errors().empty() ? "" : reader.errors()[0].error.message);
  EXPECT_EQ(st.skipped_unknown, 0);
  EXPECT_FALSE(reader.readError().has_value());
  // The known codes cover every shared log: nothing detected, no reading beyond the sensor.
  EXPECT_FALSE(reader.detectedNoReturnCode().has_value()) << reader.detectedNoReturnCode().value_or(0.0);
  EXPECT_EQ(st.bad_beams, 0);
  EXPECT_EQ(st.no_return_sentinel, 0);
  EXPECT_EQ(synthesised, want.synthesised < 0 ? want.scans : want.synthesised);
  EXPECT_EQ(st.stamps_synthesised, synthesised);
}

// Scans, beams, ODOM and PARAM counts from the README table. Synthesised stamps: intel has
// four stamps that step backwards; csail, belgioioso, fr-campus and Infinite Corridor have
// no usable stamps at all. The no-return code is the largest of the scan, so logs that mix
// 81.83 and 81.91 (fr-campus, fr101) or the 51 m band (Edmonton, Infinite Corridor) show
// the larger value only where it occurs: those are checked with the code most scans have.
INSTANTIATE_TEST_SUITE_P(
    SharedData, RealCarmenLog,
    ::testing::Values(RealLog{"intel-lab/intel-corrected.log.gz", 910, 180, 14541, 2, 81.83, 4},
                      RealLog{"mit-csail/csail-corrected.log.gz", 406, 361, 2394, 119, 81.91, -1},
                      RealLog{"fr079/freiburg-079-corrected.log.gz", 4791, 360, 9725, 187, 81.91, 0},
                      RealLog{"aces/aces-corrected.log.gz", 440, 180, 7814, 4, 50.0, 0},
                      RealLog{"belgioioso/belgioioso-corrected.log.gz", 395, 361, 4442, 171, 81.91, -1}),
    [](const auto& info) {
      std::string name = info.param.path;
      name = name.substr(0, name.find('/'));
      for (char& c : name)
        if (c == '-') c = '_';
      return name;
    });

// Logs whose scans carry more than one code: check counts and the invariant only.
struct RealLogCounts {
  const char* path;
  int64_t scans;
  int beams;
  int64_t odom;
  int64_t params;
  int64_t synthesised;  // -1: all
};

class RealCarmenLogCounts : public ::testing::TestWithParam<RealLogCounts> {};

TEST_P(RealCarmenLogCounts, MatchesReadmeTable) {
  const RealLogCounts& want = GetParam();
  const std::string path = std::string(TESSERA_DATA_DIR) + "/" + want.path;
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  int64_t scans = 0, synthesised = 0, no_return = 0;
  double previous_stamp = -1.0;
  while (auto s = reader.nextScan()) {
    ++scans;
    ASSERT_EQ(s->scan.geometry.beam_count, want.beams) << "line " << s->line_number;
    ASSERT_GT(s->scan.stamp_s, previous_stamp) << "line " << s->line_number;
    previous_stamp = s->scan.stamp_s;
    synthesised += s->stamp_source == StampSource::kSynthesised ? 1 : 0;
    no_return += s->no_return_count;
    int at_max = 0;
    for (float r : s->scan.ranges_m) {
      ASSERT_LE(static_cast<double>(r), s->scan.max_range_m);
      at_max += static_cast<double>(r) >= s->scan.max_range_m ? 1 : 0;
    }
    ASSERT_EQ(at_max, s->no_return_count) << "line " << s->line_number;
  }
  EXPECT_GT(no_return, 0);
  const CarmenStats& st = reader.stats();
  EXPECT_EQ(scans, want.scans);
  EXPECT_EQ(st.odom, want.odom);
  EXPECT_EQ(st.params, want.params);
  EXPECT_EQ(st.malformed, 0) << (reader.errors().empty() ? "" : reader.errors()[0].error.message);
  EXPECT_EQ(synthesised, want.synthesised < 0 ? want.scans : want.synthesised);
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealCarmenLogCounts,
                         ::testing::Values(RealLogCounts{"fr-campus/freiburg-campus-corrected.log.gz", 2008, 360, 17691,
                                                         245, -1},
                                           RealLogCounts{"fr101/freiburg-101-corrected.log.gz", 292, 360, 4569, 168, 0},
                                           RealLogCounts{"mit-infinite-corridor/infinite-corridor-corrected.log.gz",
                                                         1941, 180, 18191, 0, -1},
                                           RealLogCounts{"fhw/fhw-corrected.log.gz", 488, 180, 13935, 3, 0},
                                           RealLogCounts{"edmonton/edmonton-corrected.log.gz", 340, 180, 6351, 21, 0}),
                         [](const auto& info) {
                           std::string name = info.param.path;
                           name = name.substr(0, name.find('/'));
                           for (char& c : name)
                             if (c == '-') c = '_';
                           return name;
                         });

TEST(RealCarmenLogDetail, FrCampusStampsAreAllSynthesisedFromZero) {
  const std::string path = std::string(TESSERA_DATA_DIR) + "/fr-campus/freiburg-campus-corrected.log.gz";
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  auto first = reader.nextScan();
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->scan.stamp_s, 0.0);
  EXPECT_EQ(first->recorded_stamp_s, 0.0);
  EXPECT_DOUBLE_EQ(first->scan.T_vehicle_sensor.x_m, -0.04);  // Freiburg robots' laser offset
  auto second = reader.nextScan();
  ASSERT_TRUE(second.has_value());
  EXPECT_NEAR(second->scan.stamp_s, 0.2, 1e-12);
}

TEST(RealCarmenLogDetail, IntelFirstScan) {
  const std::string path = std::string(TESSERA_DATA_DIR) + "/intel-lab/intel-corrected.log.gz";
  if (!fs::exists(path)) GTEST_SKIP() << "needs " << path;
  CarmenLogReader reader = OpenOrDie(path);
  auto s = reader.nextScan();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->stamp_source, StampSource::kRecorded);
  EXPECT_DOUBLE_EQ(s->scan.stamp_s, 32.9068);
  EXPECT_DOUBLE_EQ(s->scan.T_world_vehicle.x_m, 0.600266);
  EXPECT_DOUBLE_EQ(s->scan.T_world_vehicle.yaw_rad, -0.354665);
  EXPECT_DOUBLE_EQ(s->scan.T_vehicle_sensor.x_m, 0.0);
  EXPECT_FLOAT_EQ(s->scan.ranges_m[0], 1.09f);
}

}  // namespace
}  // namespace tessera
