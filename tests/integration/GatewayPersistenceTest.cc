// The gateway's crash and restart, with real processes: a laser replays a real log
// into fusion; the gateway keeps the world map in a file (--map-file). After the
// gateway is SIGKILLed and restarted on the same file, it serves the map as of its
// last save at once (the same /map.png), skips the re-delivered tessera/map_update
// history it already holds (duplicates), then goes on applying what fusion publishes
// next and ends equal to the map of a second gateway that started from nothing
// (seeded from tessera/grid, no file).
#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/PaletteIndices.h"
#include "integration/TesseraProcess.h"

namespace tessera {
namespace {

using nlohmann::json;

const std::string kIntel = IntelLabLog();

class GatewayPersistence : public IntegrationTest {
 protected:
  GatewayPersistence() : IntegrationTest("persist", kIntel) {}
  std::vector<std::string> Gateway(const std::string& map_file) const {
    std::vector<std::string> a = {"gateway", "--domain", domain_, "--port", "0", "--save-period-s", "0.5"};
    if (!map_file.empty()) a.insert(a.end(), {"--map-file", map_file});
    return a;
  }
  static json Status(int port) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status != 200) return json::object();
    json j = json::parse(r.body, nullptr, false);
    return j.is_object() ? j : json::object();
  }
  // Waits until the map stopped changing for a second (fusion publishes at 4 Hz).
  static json Settled(int port, const std::function<bool(const json&)>& also, double timeout_s = 60.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json st;
    uint64_t last_version = ~uint64_t{0};
    int same = 0;
    while (std::chrono::steady_clock::now() < end) {
      st = Status(port);
      const uint64_t v = st.contains("map") ? st["map"].value("version", uint64_t{0}) : 0;
      same = v == last_version ? same + 1 : 0;
      last_version = v;
      if (same >= 5 && also(st)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return st;
  }
  static std::string MapPng(int port) {
    const HttpReply r = HttpGet(port, "/map.png");
    EXPECT_EQ(r.status, 200) << r.body.substr(0, 200);
    return r.body;
  }
};

TEST_F(GatewayPersistence, SigkilledGatewayRestartsFromItsFileThenFollowsFusion) {
  const std::string map_file = (dir_ / "world.twmf").string();
  TesseraProcess fusion("fusion", {"fusion", "--domain", domain_}, dir_);
  auto gateway = std::make_unique<TesseraProcess>("gateway1", Gateway(map_file), dir_);
  int port = GatewayPort(*gateway);
  ASSERT_GT(port, 0) << gateway->err();
  auto laser = [&](const std::string& name, int scans) {
    TesseraProcess p(name, {"laser", "--source", "log", "--log", kIntel, "--sensor-id", "intel", "--replay", "fast",
                  "--max-scans", std::to_string(scans), "--domain", domain_},
           dir_);
    EXPECT_EQ(p.waitExit(120.0), 0) << p.err();
  };
  laser("laser1", 40);
  // Everything fused, applied and saved.
  json st = Settled(port, [](const json& s) {
    return s.value("samples_fused", 0) == 40 && s["map"]["last_save"].is_object() &&
           s["map"]["last_save"]["ok"] == true &&
           s["map"]["last_save"]["version"] == s["map"]["version"];
  });
  ASSERT_EQ(st.value("samples_fused", 0), 40) << st.dump();
  ASSERT_EQ(st["map"]["last_save"]["version"], st["map"]["version"]) << st.dump();
  EXPECT_EQ(st["map"]["load"]["result"], "absent");
  EXPECT_GT(st["map"]["updates_applied"].get<int>(), 0);
  EXPECT_EQ(st["map"]["updates_rejected"], 0);
  const std::string before = MapPng(port);
  const Indexed before_px = DecodeIndices(before);
  ASSERT_GT(before_px.width, 0);
  int known = 0;
  for (uint8_t v : before_px.px) known += v != 250;  // 250: unknown (docs/tiles.md)
  ASSERT_GT(known, 10000);

  // Crash: no chance to save at exit.
  gateway->kill9();
  ASSERT_FALSE(gateway->running());
  ASSERT_TRUE(fs::exists(map_file));
  gateway = std::make_unique<TesseraProcess>("gateway2", Gateway(map_file), dir_);
  port = GatewayPort(*gateway);
  ASSERT_GT(port, 0) << gateway->err();
  // At once: the saved map, before anything new arrives.
  st = Status(port);
  EXPECT_EQ(st["map"]["load"]["result"], "loaded") << st.dump();
  EXPECT_EQ(MapPng(port), before);
  // The re-delivered history is skipped as duplicates; nothing changes the map.
  st = Settled(port, [](const json& s) { return s["map"].value("duplicates", 0) > 0; });
  EXPECT_GT(st["map"]["duplicates"].get<int>(), 0) << st.dump();
  EXPECT_EQ(st["map"]["updates_applied"], 0) << st.dump();
  EXPECT_EQ(st["map"]["sequence_gaps"], 0) << st.dump();
  EXPECT_EQ(MapPng(port), before);

  // A reference that starts from nothing (seeded from tessera/grid), then more scans.
  TesseraProcess fresh("gateway3", Gateway(""), dir_);
  const int fresh_port = GatewayPort(fresh);
  ASSERT_GT(fresh_port, 0) << fresh.err();
  laser("laser2", 80);  // the same 40 again, then 40 more: the map changes everywhere
  auto done = [](const json& s) { return s.value("samples_fused", 0) == 120; };
  st = Settled(port, done);
  // The reference reads two transient-local histories, the deltas and the grid's
  // absolute chunks, in whichever order its readers match. Grid chunks first: they
  // seed. Deltas first, with the history beginning at the session's first update:
  // every chunk's deltas chain from unknown, the map holds fusion's values exactly,
  // and the grid chunks are ignored as covered. Either way each chunk received is
  // one or the other (and the maps below are equal).
  auto accounted = [&](const json& s) {
    const json& w = s["map"];
    return done(s) && s.value("grid_chunks_received", 0) > 0 &&
           w.value("grid_chunks_seeded", 0) + w.value("grid_chunks_ignored", 0) == s.value("grid_chunks_received", 0);
  };
  const json ref = Settled(fresh_port, accounted);
  ASSERT_EQ(st.value("samples_fused", 0), 120) << st.dump();
  EXPECT_GT(st["map"]["updates_applied"].get<int>(), 0);
  EXPECT_EQ(st["map"]["sequence_gaps"], 0) << st.dump();
  EXPECT_TRUE(accounted(ref)) << ref.dump();

  const Indexed a = DecodeIndices(MapPng(port)), b = DecodeIndices(MapPng(fresh_port));
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_GT(a.width, 0);
  // Equal within float rounding: the same known cells, shades at most one step apart.
  int differ = 0, changed = 0;
  for (size_t i = 0; i < a.px.size(); ++i) {
    ASSERT_EQ(a.px[i] == 250, b.px[i] == 250) << "pixel " << i;
    differ += std::abs(int(a.px[i]) - int(b.px[i])) > 1;
  }
  if (a.width == before_px.width && a.height == before_px.height)
    for (size_t i = 0; i < a.px.size(); ++i) changed += a.px[i] != before_px.px[i];
  else
    changed = 1;
  EXPECT_EQ(differ, 0);
  EXPECT_GT(changed, 0) << "the second replay changed nothing";

  EXPECT_EQ(gateway->stop(), 0) << gateway->err();
  EXPECT_EQ(fresh.stop(), 0) << fresh.err();
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
}

TEST_F(GatewayPersistence, ACorruptFileIsSetAsideAndTheGatewayStartsEmpty) {
  const std::string map_file = (dir_ / "world.twmf").string();
  {
    std::ofstream f(map_file, std::ios::binary);
    f << "TWMF this is not a map file at all, just bytes that start like one........";
  }
  TesseraProcess gateway("gateway", Gateway(map_file), dir_);
  const int port = GatewayPort(gateway);
  ASSERT_GT(port, 0) << gateway.err();
  const json st = Status(port);
  EXPECT_EQ(st["map"]["load"]["result"], "refused") << st.dump();
  EXPECT_NE(st["map"]["load"]["error"].get<std::string>().find("map file"), std::string::npos) << st.dump();
  const std::string aside = st["map"]["load"]["set_aside_as"];
  EXPECT_TRUE(fs::exists(aside));
  EXPECT_NE(aside.find(".corrupt-"), std::string::npos);
  EXPECT_NE(gateway.err().find("cannot use map file"), std::string::npos) << gateway.err();
  EXPECT_TRUE(gateway.running());
  EXPECT_EQ(gateway.stop(), 0) << gateway.err();
}

}  // namespace
}  // namespace tessera
