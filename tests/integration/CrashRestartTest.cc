// Crash and restart, with real processes on one DDS domain: a laser
// replays the first kScans scans of intel-lab into fusion, a gateway keeps the world
// map in its --map-file. One uninterrupted run gives the reference map; then each
// process is SIGKILLed in turn during a replay while the others go on, and restarted:
//
//  - the laser: restarted to resume the log after the scans fusion had fused
//    (`tessera laser --skip-scans K`, K = fusion's samples_fused once its queues are
//    drained); it starts again at sequence 1, which fusion takes as a restart;
//  - the gateway (same run): restarted on its map file, it holds the map as of its
//    last save, then applies the updates that followed from fusion's transient-local
//    tessera/map_update history;
//  - fusion (a second run): the new process starts with an empty grid and a new
//    session; the gateway keeps its map and adds the new session's deltas to it.
//
// The final maps are compared cell by cell, in log-odds, from the map files the
// gateways write when they stop (gateway/MapStore.h). What "equal" means, per case,
// is documented in docs/reliability.md ("Crash and restart") and at the assertions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "core/WorldGrid.h"
#include "gateway/MapStore.h"
#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

using nlohmann::json;

const std::string kIntel = IntelLabLog();
// 300 scans: about a minute of the robot's drive (its size and run times:
// docs/reliability.md, "Crash and restart"). Kills happen at fixed fractions of it.
constexpr int kScans = 300;

// Trinary classes as /map.pgm exports them (docs/gateway.md): occupied when
// p > 0.65, free when p < 0.196, otherwise (and when never observed) unknown.
enum class CellClass { kUnknown, kFree, kOccupied };
CellClass Classify(bool observed, float log_odds) {
  if (!observed) return CellClass::kUnknown;
  const double p = 1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(log_odds)));
  return p > 0.65 ? CellClass::kOccupied : p < 0.196 ? CellClass::kFree : CellClass::kUnknown;
}

// A map as the gateway saved it, level 0 over its observed bounds.
struct SavedMap {
  CellBounds bounds;
  std::vector<float> value, observed;  // row-major over bounds; observed: 0 or 1
  bool at(int64_t x, int64_t y, float* v) const {
    if (x < bounds.min_x || x >= bounds.max_x || y < bounds.min_y || y >= bounds.max_y) return false;
    const size_t i = static_cast<size_t>((y - bounds.min_y) * (bounds.max_x - bounds.min_x) + (x - bounds.min_x));
    *v = value[i];
    return observed[i] > 0.5f;
  }
};

SavedMap LoadSavedMap(const fs::path& file) {
  SavedMap out;
  std::ifstream f(file, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto contents = DecodeMapFile(bytes);
  EXPECT_TRUE(contents.ok()) << file << ": " << (contents ? "" : contents.error().ToString());
  if (!contents || contents->bounds.empty()) return out;
  out.bounds = contents->bounds;
  const size_t n = static_cast<size_t>((out.bounds.max_x - out.bounds.min_x) * (out.bounds.max_y - out.bounds.min_y));
  out.value.resize(n);
  out.observed.resize(n);
  const Status st = contents->map.readLevel(0, out.bounds, out.value.data(), out.observed.data());
  EXPECT_TRUE(st.ok()) << (st ? "" : st.error().ToString());
  return out;
}

struct Comparison {
  int64_t observed_a = 0, observed_b = 0;
  int64_t observed_in_one_only = 0;  // observed in one map and not in the other
  double max_abs_diff = 0.0;         // over cells observed in both
  int64_t differ_by_1 = 0;           // of those, |dL| > 1
  int64_t classified = 0;            // free or occupied in at least one map
  int64_t class_agree = 0;           // of those, the same class in both
  // Where the cells with |dL| > 1 are, to tell one scan's endpoints (spread over the
  // sensor's range) from a chunk the gateway got wrong (64 x 64 cells).
  CellBounds differ_by_1_bounds;
  std::set<std::pair<int64_t, int64_t>> differ_by_1_chunks;
  int64_t differ_by_1_b_higher = 0;  // of those, b's value is the higher
  std::string str() const {
    std::string s = "observed " + std::to_string(observed_a) + " / " + std::to_string(observed_b) + ", in one only " +
                    std::to_string(observed_in_one_only) + ", max |dL| " + std::to_string(max_abs_diff) +
                    ", |dL| > 1 in " + std::to_string(differ_by_1) + ", classes agree " +
                    std::to_string(class_agree) + " of " + std::to_string(classified);
    if (differ_by_1 > 0)
      s += " (|dL| > 1: cells x " + std::to_string(differ_by_1_bounds.min_x) + ".." +
           std::to_string(differ_by_1_bounds.max_x) + ", y " + std::to_string(differ_by_1_bounds.min_y) + ".." +
           std::to_string(differ_by_1_bounds.max_y) + " in " + std::to_string(differ_by_1_chunks.size()) +
           " chunks, higher in the second map in " + std::to_string(differ_by_1_b_higher) + ")";
    return s;
  }
};

Comparison Compare(const SavedMap& a, const SavedMap& b) {
  Comparison c;
  const CellBounds u = Union(a.bounds, b.bounds);
  for (int64_t y = u.min_y; y < u.max_y; ++y)
    for (int64_t x = u.min_x; x < u.max_x; ++x) {
      float va = 0.0f, vb = 0.0f;
      const bool oa = a.at(x, y, &va), ob = b.at(x, y, &vb);
      c.observed_a += oa;
      c.observed_b += ob;
      c.observed_in_one_only += oa != ob;
      if (oa && ob) {
        const double d = std::abs(static_cast<double>(va) - vb);
        c.max_abs_diff = std::max(c.max_abs_diff, d);
        if (d > 1.0) {
          ++c.differ_by_1;
          c.differ_by_1_b_higher += vb > va;
          c.differ_by_1_bounds = Union(c.differ_by_1_bounds, CellBounds{x, y, x + 1, y + 1});
          static_assert(WorldGrid::kChunkCells == 64);
          c.differ_by_1_chunks.emplace(x >> 6, y >> 6);  // floor division
        }
      }
      const CellClass ca = Classify(oa, va), cb = Classify(ob, vb);
      if (ca == CellClass::kUnknown && cb == CellClass::kUnknown) continue;
      ++c.classified;
      c.class_agree += ca == cb;
    }
  return c;
}

class CrashRestart : public IntegrationTest {
 protected:
  CrashRestart() : IntegrationTest("crash", kIntel) {}

  // Status at 4 Hz (default 1 Hz) to settle sooner; it does not touch the map. The
  // laser case asks for 20 Hz: it kills the laser once a third of the replay is fused,
  // as seen in this status, and at 4 Hz the replay (paced by fusion) can be fused
  // whole before the kill lands.
  std::unique_ptr<TesseraProcess> Fusion(const fs::path& dir, const std::string& name,
                                         const char* status_hz = "4") const {
    return std::make_unique<TesseraProcess>(
        name, std::vector<std::string>{"fusion", "--domain", domain_, "--status-hz", status_hz}, dir);
  }
  std::unique_ptr<TesseraProcess> Gateway(const fs::path& dir, const std::string& name, int* port) const {
    auto p = std::make_unique<TesseraProcess>(name,
                                              std::vector<std::string>{"gateway", "--domain", domain_, "--port", "0",
                                                                       "--save-period-s", "0.5", "--map-file",
                                                                       (dir / "world.twmf").string()},
                                              dir);
    *port = GatewayPort(*p);
    return p;
  }
  // The runs that kill a process mid-replay cap the replay's rate (kKillRunHz):
  // uncapped, fusion can take the 300 scans faster than the status's lag (the 4 Hz
  // status, then a 250 ms poll), so a kill meant for half-way can land after the
  // laser has written its last scan, and the restarted fusion then has nothing to
  // hear (docs/reliability.md, "Crash and restart"). At 50 scans/s the replay lasts
  // 6 s and the lag is worth about 25 scans.
  static constexpr double kKillRunHz = 50.0;
  std::unique_ptr<TesseraProcess> Laser(const fs::path& dir, const std::string& name, int skip, int scans,
                                        double max_hz = 0.0) const {
    return std::make_unique<TesseraProcess>(
        name,
        std::vector<std::string>{"laser", "--source", "log", "--log", kIntel, "--sensor-id", "intel", "--replay", "fast",
                                 "--replay-max-hz", std::to_string(max_hz), "--skip-scans", std::to_string(skip),
                                 "--max-scans", std::to_string(scans), "--domain", domain_},
        dir);
  }
  static json Status(int port) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status != 200) return json::object();
    json j = json::parse(r.body, nullptr, false);
    return j.is_object() ? j : json::object();
  }
  static int Fused(const json& st) { return st.value("samples_fused", 0); }
  // The gateway's map holds every sample fusion fused (gateway/MapFeed.cc): without
  // it, a map saved before fusion's last publication reached the gateway misses the
  // last scans (a slow machine can hold that up beyond Settle's 1.5 s of stability).
  static bool CaughtUp(const json& st) { return st.value("map_caught_up", false); }
  // The processes' stderr, for a failure's message.
  static std::string Logs(const fs::path& dir, const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& n : names) out += "--- " + n + ".err\n" + ReadFile(dir / (n + ".err"));
    return out;
  }
  // Polls the gateway's status every 250 ms until `done` holds on `stable_polls`
  // consecutive answers with the same map version (and fusion's samples_fused).
  static json Settle(int port, const std::function<bool(const json&)>& done, int stable_polls = 6,
                     double timeout_s = 120.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json st;
    std::pair<uint64_t, int> last{~uint64_t{0}, -1};
    int same = 0;
    while (std::chrono::steady_clock::now() < end) {
      st = Status(port);
      const std::pair<uint64_t, int> now{st.contains("map") ? st["map"].value("version", uint64_t{0}) : 0,
                                         Fused(st)};
      same = now == last && done(st) ? same + 1 : 0;
      last = now;
      if (same >= stable_polls) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return st;
  }
  // The uninterrupted run: the reference map.
  SavedMap Reference() {
    const fs::path dir = dir_ / "reference";
    fs::create_directories(dir);
    auto fusion = Fusion(dir, "fusion");
    int port = 0;
    auto gateway = Gateway(dir, "gateway", &port);
    EXPECT_GT(port, 0) << gateway->err();
    auto laser = Laser(dir, "laser", 0, kScans);
    EXPECT_EQ(laser->waitExit(180.0), 0) << laser->err();
    const json st = Settle(port, [](const json& s) { return Fused(s) == kScans && CaughtUp(s); });
    EXPECT_EQ(Fused(st), kScans) << st.dump();
    EXPECT_EQ(gateway->stop(), 0) << gateway->err();  // saves at exit
    EXPECT_EQ(fusion->stop(), 0) << fusion->err();
    return LoadSavedMap(dir / "world.twmf");
  }
};

// (a) the laser, then (c) the gateway, SIGKILLed during one replay and restarted.
// Both restarts lose nothing, so the final map equals the uninterrupted one up to
// float rounding: the same observed cells, and log-odds within 1e-3 (the gateway
// sums fusion's per-publication float deltas and stores Haar coefficients in float;
// the measured differences: docs/reliability.md). A scan missing or counted twice
// would move every unsaturated cell it sees by that scan's log-odds, far more than 1e-3.
TEST_F(CrashRestart, KilledLaserAndGatewayRejoinAndTheMapEqualsTheUninterruptedOne) {
  const SavedMap ref = Reference();
  ASSERT_GT(ref.value.size(), 0u);

  const fs::path dir = dir_ / "laser-gateway";
  fs::create_directories(dir);
  auto fusion = Fusion(dir, "fusion", "20");
  int port = 0;
  auto gateway = Gateway(dir, "gateway1", &port);
  ASSERT_GT(port, 0) << gateway->err();
  auto laser = Laser(dir, "laser1", 0, kScans, kKillRunHz);

  // (a) SIGKILL the laser a third of the way in.
  ASSERT_TRUE(WaitUntil(120.0, [&] { return Fused(Status(port)) >= kScans / 3 || !laser->running(); }))
      << Status(port).dump();
  ASSERT_TRUE(laser->running()) << "the replay ended before the kill: " << laser->err();
  laser->kill9();
  // What fusion had received is fused; what was on the wire is lost with the writer.
  // Settled: the sensor's liveliness lost (1 s lease), its queue empty, the count still.
  json st = Settle(port, [](const json& s) {
    return s.contains("sensors") && s["sensors"].size() == 1 && s["sensors"][0].value("alive", true) == false &&
           s["sensors"][0].value("queue_depth", -1) == 0;
  });
  const int resumed_after = Fused(st);
  ASSERT_GE(resumed_after, kScans / 3) << st.dump();
  ASSERT_LT(resumed_after, kScans) << st.dump();
  EXPECT_EQ(st.value("samples_rejected", -1), 0) << st.dump();
  // The restarted laser resumes the log after them, from sequence 1 (a restart).
  laser = Laser(dir, "laser2", resumed_after, kScans - resumed_after, kKillRunHz);

  // (c) SIGKILL the gateway once the restarted laser's scans are being fused (soon
  // after it rejoined, so that the replay still has most of its way to go on a fast
  // machine too) and the gateway has saved the map.
  ASSERT_TRUE(WaitUntil(120.0, [&] {
    const json s = Status(port);
    return (Fused(s) >= resumed_after + 20 && s["map"]["last_save"].is_object() &&
            s["map"]["last_save"].value("ok", false)) ||
           !laser->running();
  })) << Status(port).dump();
  ASSERT_TRUE(laser->running()) << "the replay ended before the gateway was killed: " << laser->err();
  const json before_kill = Status(port);
  gateway->kill9();
  gateway = Gateway(dir, "gateway2", &port);
  ASSERT_GT(port, 0) << gateway->err();
  st = Status(port);
  EXPECT_EQ(st["map"]["load"]["result"], "loaded") << st.dump();

  EXPECT_EQ(laser->waitExit(180.0), 0) << laser->err();
  st = Settle(port, [](const json& s) { return Fused(s) == kScans && CaughtUp(s); });
  ASSERT_EQ(Fused(st), kScans) << st.dump();
  EXPECT_EQ(st.value("samples_rejected", -1), 0) << st.dump();
  // Fusion took laser2's sequence 1 as a restart: every sample fused, none out of order.
  EXPECT_EQ(st["sensors"][0].value("last_sequence", 0), kScans - resumed_after) << st.dump();
  // The restarted gateway skipped what its file held and applied the rest, no gap.
  EXPECT_GT(st["map"].value("updates_applied", 0), 0) << st.dump();
  EXPECT_EQ(st["map"].value("sequence_gaps", -1), 0) << st.dump();
  EXPECT_EQ(st["map"].value("updates_rejected", -1), 0) << st.dump();
  EXPECT_EQ(st["map"]["sessions"].size(), 1u) << st.dump();
  EXPECT_EQ(gateway->stop(), 0) << gateway->err();
  EXPECT_EQ(fusion->stop(), 0) << fusion->err();

  const Comparison c = Compare(ref, LoadSavedMap(dir / "world.twmf"));
  std::printf("laser killed after %d fused scans, gateway killed at map version %llu: %s\n", resumed_after,
              static_cast<unsigned long long>(before_kill["map"].value("version", uint64_t{0})), c.str().c_str());
  EXPECT_GT(c.observed_a, 100000) << c.str();
  EXPECT_EQ(c.observed_in_one_only, 0) << c.str();
  EXPECT_LE(c.max_abs_diff, 1e-3) << c.str() << "\nfinal status: " << st.dump() << "\n"
                                  << Logs(dir, {"laser1", "laser2", "fusion", "gateway1", "gateway2"});
}

// (b) fusion SIGKILLed once it reports half the scans fused, and restarted. Its grid
// is lost; the gateway keeps the world map and adds the new session's deltas onto it
// (clamped, WorldMap::apply). Lost for good: the scans the old fusion had taken but
// not yet published (its queue, --queue 8, the DDS histories, 16 models on each side,
// and at most one 250 ms publication period); the laser waits for the new fusion
// instead of writing into nothing (dds/SensorModelPublisher.cc). And the clamp now acts in two
// stages (old map, then the new session's clamped sum) instead of one. So the map is
// not equal: the measure is the trinary class of every cell free or occupied in either
// map (map.pgm's classes). The measured agreement, and how it falls with the scans in
// flight: docs/reliability.md, "Crash and restart"; the bound of 93% leaves room for
// a kill at a worse point of the drive. It does not tell tens of lost scans
// from the crash's own (the drive re-observes the same rooms): that the new session
// reached the map is checked by its counters. Doubled scans would not show here either
// (clamped log-odds converge): the laser and gateway case compares log-odds.
TEST_F(CrashRestart, KilledFusionRejoinsAndTheMapAgreesWithTheUninterruptedOne) {
  const SavedMap ref = Reference();
  ASSERT_GT(ref.value.size(), 0u);

  const fs::path dir = dir_ / "fusion";
  fs::create_directories(dir);
  auto fusion = Fusion(dir, "fusion1");
  int port = 0;
  auto gateway = Gateway(dir, "gateway", &port);
  ASSERT_GT(port, 0) << gateway->err();
  auto laser = Laser(dir, "laser", 0, kScans, kKillRunHz);

  ASSERT_TRUE(WaitUntil(120.0, [&] { return Fused(Status(port)) >= kScans / 2 || !laser->running(); }))
      << Status(port).dump();
  ASSERT_TRUE(laser->running()) << "the replay ended before the kill: " << laser->err();
  const json at_kill = Status(port);
  const int fused_before_kill = Fused(at_kill);  // at least: fusion's status lags
  fusion->kill9();
  fusion = Fusion(dir, "fusion2");
  // The laser goes on into the new fusion (after the old one's participant lease
  // expires: up to 20 s of blocked writes) and ends its replay.
  EXPECT_EQ(laser->waitExit(180.0), 0) << laser->err();
  json st = Settle(port, [](const json& s) {
    return s.contains("map") && s["map"]["sessions"].size() == 2 && s.contains("sensors") &&
           s["sensors"].size() == 1 && s["sensors"][0].value("queue_depth", -1) == 0 && CaughtUp(s);
  });
  ASSERT_EQ(st["map"]["sessions"].size(), 2u) << st.dump() << "\n"
                                                  << Logs(dir, {"laser", "fusion1", "fusion2", "gateway"});
  const int fused_by_new = Fused(st);
  EXPECT_GT(fused_by_new, 0) << st.dump();
  EXPECT_LT(fused_by_new, kScans - kScans / 2 + 1) << st.dump();
  EXPECT_EQ(st["map"].value("updates_rejected", -1), 0) << st.dump();
  EXPECT_EQ(st["map"].value("sequence_gaps", -1), 0) << st.dump();
  // The new session's deltas went into the map (not only the old session's map kept).
  EXPECT_GT(st["map"].value("updates_applied", 0), at_kill["map"].value("updates_applied", 0))
      << st.dump();
  EXPECT_NE(laser->err().find("published " + std::to_string(kScans)), std::string::npos) << laser->err();
  EXPECT_EQ(gateway->stop(), 0) << gateway->err();
  EXPECT_EQ(fusion->stop(), 0) << fusion->err();

  const Comparison c = Compare(ref, LoadSavedMap(dir / "world.twmf"));
  const double agree = c.classified > 0 ? static_cast<double>(c.class_agree) / static_cast<double>(c.classified) : 0.0;
  std::printf("fusion killed at >= %d fused scans, the new one fused %d (lost <= %d): %s (%.4f)\n", fused_before_kill,
              fused_by_new, kScans - fused_by_new - fused_before_kill, c.str().c_str(), agree);
  EXPECT_GT(c.classified, 100000) << c.str();
  EXPECT_GE(agree, 0.93) << c.str();
}

}  // namespace
}  // namespace tessera
