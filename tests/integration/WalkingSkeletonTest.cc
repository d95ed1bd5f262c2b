// End to end, as deployed: three OS processes (laser, fusion, gateway) talking
// Fast DDS on loopback, a real CARMEN log in, PNG tiles out over HTTP. The test
// checks tiles against the scans themselves: hit points occupied, the middle of
// each beam free, unseen space unknown; and that bad input at each boundary is
// answered with an error and a counter while every process keeps running.
#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "SensorModelPubSubTypes.h"
#include "components/CarmenLogReader.h"
#include "dds/DdsContext.h"
#include "dds/SensorModelCodec.h"
#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/PaletteIndices.h"
#include "integration/TesseraProcess.h"

namespace tessera {
namespace {

using nlohmann::json;

const std::string kIntel = IntelLabLog();
constexpr int kScans = 50;

class WalkingSkeleton : public IntegrationTest {
 protected:
  WalkingSkeleton() : IntegrationTest("skeleton", kIntel) {}
  void SetUp() override {
    IntegrationTest::SetUp();
    if (IsSkipped()) return;
    std::printf("domain %d, logs in %s\n", domain_id_, dir_.c_str());
  }
  // A copy of the first scans of the Intel log with one garbage line among them.
  fs::path LogWithGarbage(int* garbage_line) {
    gzFile in = gzopen(kIntel.c_str(), "rb");
    const fs::path out_path = dir_ / "intel-50.log";
    std::ofstream out(out_path);
    char line[1 << 16];
    int n = 0, scans = 0;
    while (scans < kScans + 5 && gzgets(in, line, sizeof line) != nullptr) {
      out << line;
      ++n;
      if (std::strncmp(line, "FLASER", 6) == 0 && ++scans == 10) {
        out << "FLASER 180 1.0 2.0 this is not a scan\n";
        *garbage_line = ++n;
      }
    }
    gzclose(in);
    return out_path;
  }
  json Status(int port) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status != 200) return {};
    return json::parse(r.body, nullptr, false);
  }
};

TEST_F(WalkingSkeleton, ScansBecomeTilesAndBadInputIsCountedNotFatal) {
  const std::string& d = domain_;
  TesseraProcess fusion("fusion", {"fusion", "--domain", d}, dir_);
  TesseraProcess gateway("gateway", {"gateway", "--domain", d, "--port", "0"}, dir_);
  const int port = GatewayPort(gateway);
  ASSERT_GT(port, 0) << "gateway printed no URL; stderr:\n" << gateway.err();

  int garbage_line = 0;
  const fs::path log = LogWithGarbage(&garbage_line);
  TesseraProcess laser("laser",
                       {"laser", "--source", "log", "--log", log.string(), "--sensor-id", "intel", "--replay", "fast",
                        "--max-scans", std::to_string(kScans), "--domain", d},
                       dir_);
  ASSERT_EQ(laser.waitExit(120.0), 0) << laser.err();
  // The malformed log line: a clear error naming the line, the replay goes on.
  EXPECT_NE(laser.err().find("line " + std::to_string(garbage_line) + ":"), std::string::npos) << laser.err();
  EXPECT_NE(laser.err().find("1 malformed"), std::string::npos) << laser.err();

  json st;
  for (int i = 0; i < 200; ++i) {
    st = Status(port);
    if (st.is_object() && st.value("samples_fused", 0) == kScans) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(st.is_object());
  ASSERT_EQ(st["samples_fused"], kScans) << st.dump();
  EXPECT_EQ(st["sensors_seen"], 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the last grid publication (4 Hz)
  st = Status(port);
  const int z = st["pyramid"]["max_zoom"];
  const double cell = st["pyramid"]["cell_m"];
  const int64_t origin_x = std::llround(st["pyramid"]["origin_m"][0].get<double>() / cell);
  const int64_t origin_top = std::llround(st["pyramid"]["origin_m"][1].get<double>() / cell);

  // Tiles at the finest zoom, fetched once each.
  std::map<std::pair<int64_t, int64_t>, std::vector<uint8_t>> tiles;
  auto index_at = [&](double x_m, double y_m) -> int {
    const int64_t ix = static_cast<int64_t>(std::floor(x_m / cell)) - origin_x;
    const int64_t iy = origin_top - 1 - static_cast<int64_t>(std::floor(y_m / cell));  // rows down from the top
    if (ix < 0 || iy < 0) return -1;
    const std::pair<int64_t, int64_t> key{ix / 256, iy / 256};
    if (!tiles.count(key)) {
      const HttpReply r = HttpGet(port, "/tiles/" + std::to_string(z) + "/" + std::to_string(key.first) + "/" +
                                            std::to_string(key.second) + ".png");
      tiles[key] = r.status == 200 ? DecodeIndices(r.body).px : std::vector<uint8_t>{};
    }
    const auto& t = tiles[key];
    if (t.size() != 256u * 256u) return -1;
    return t[static_cast<size_t>((iy % 256) * 256 + ix % 256)];
  };
  // Palette (docs/tiles.md): 0 white = free ... 249 black = occupied, 250 unknown.
  constexpr int kUnknown = 250, kHalf = 125;
  auto reader = CarmenLogReader::Open(kIntel);
  ASSERT_TRUE(reader.ok());
  int hits = 0, hits_occupied = 0, mids = 0, mids_free = 0;
  for (int s = 0; s < kScans; ++s) {
    auto scan = reader->nextScan();
    ASSERT_TRUE(scan.has_value());
    const LaserScan& ls = scan->scan;
    const Pose2 T_world_sensor = ls.T_world_vehicle * ls.T_vehicle_sensor;
    for (int b = 0; b < ls.geometry.beam_count; b += 7) {
      const double r = ls.ranges_m[static_cast<size_t>(b)];
      if (r >= ls.max_range_m || r < 0.5) continue;
      const double a = ls.geometry.angleOf(b);
      // The far edge of the hit's radial cell is the reading; its centre sits 2.5 cm in.
      const Eigen::Vector2d hit = T_world_sensor * Eigen::Vector2d((r - 0.02) * std::cos(a), (r - 0.02) * std::sin(a));
      const Eigen::Vector2d mid = T_world_sensor * Eigen::Vector2d(0.5 * r * std::cos(a), 0.5 * r * std::sin(a));
      const int h = index_at(hit.x(), hit.y()), m = index_at(mid.x(), mid.y());
      ++hits, ++mids;
      hits_occupied += h > kHalf && h != kUnknown;
      mids_free += m < kHalf;
    }
  }
  ASSERT_GT(hits, 500);
  // Later scans may see a hit cell as free from another angle (cells straddle a
  // wall) and discretisation puts some hits in the neighbouring cell, so not all
  // are occupied; but a map that put walls in the wrong place would score near 0.
  EXPECT_GT(hits_occupied, hits * 6 / 10) << hits_occupied << " of " << hits;
  EXPECT_GT(mids_free, mids * 9 / 10) << mids_free << " of " << mids;
  // Far outside everything the robot saw: unknown.
  EXPECT_EQ(index_at(origin_x * cell + 1.0, origin_top * cell - 1.0), kUnknown);

  // Bad tile requests: 4xx and counted, the gateway stays up.
  EXPECT_EQ(HttpGet(port, "/tiles/" + std::to_string(z + 1) + "/0/0.png").status, 404);
  EXPECT_EQ(HttpGet(port, "/tiles/0/1/0.png").status, 404);
  EXPECT_EQ(HttpGet(port, "/tiles/a/b/c.png").status, 400);
  st = Status(port);
  EXPECT_GE(st["gateway"]["not_found"].get<int>(), 2);
  EXPECT_GE(st["gateway"]["bad_requests"].get<int>(), 1);

  // A DDS sample with inconsistent sizes: rejected with a reason, counted, map untouched.
  {
    DdsOptions o;
    o.domain_id = domain_id_;
    auto ctx = DdsContext::Create(o);
    ASSERT_TRUE(ctx.ok());
    auto w = (*ctx)->createWriter(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(WaitForMatch(*w, 1, 10.0));
    SensorModelSample bad;
    bad.sensor_id = "intruder";
    bad.sequence = 1;
    bad.model = PolarModel({-M_PI / 2, M_PI / 180, 180, M_PI / 180}, {0.0, 0.05, 100});
    bad.model.at(0, 10) = 5.0f;
    msg::SensorModel m;
    ASSERT_TRUE(EncodeSensorModel(bad, {}, m).ok());
    m.beam_count(181);  // says 181 beams, carries run counts for 180
    ASSERT_TRUE((*w)->write(&m));
    (*w)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  }
  for (int i = 0; i < 50; ++i) {
    st = Status(port);
    if (st.value("samples_rejected", 0) >= 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(st["samples_rejected"], 1) << st.dump();
  EXPECT_EQ(st["samples_fused"], kScans);
  EXPECT_NE(st["fusion_last_error"].get<std::string>().find("beam_run_count"), std::string::npos) << st.dump();
  EXPECT_TRUE(fusion.running());
  EXPECT_TRUE(gateway.running());

  // Clean shutdown on SIGTERM.
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
  EXPECT_EQ(gateway.stop(), 0) << gateway.err();
}

}  // namespace
}  // namespace tessera
