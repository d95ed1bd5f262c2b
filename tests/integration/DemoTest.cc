// `tessera demo` as a user runs it: it prints the viewer URL on a line of its own,
// serves a map of its simulated world within a minute, and on SIGTERM every child
// ends and no shared-memory segment is left behind (also with the shm transport).
// With --shards 2 the gateway lists both fusion shards live, and the demo ends by
// itself after --duration with every process stopped cleanly.
#include <gtest/gtest.h>

#include <cstdlib>

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

// The /proc folders of the processes whose command line carries "--domain D": the
// demo and its children.
std::vector<fs::path> ProcessesOnDomain(int domain) {
  std::vector<fs::path> found;
  const std::string needle = std::string("--domain") + '\0' + std::to_string(domain) + '\0';
  for (const auto& e : fs::directory_iterator("/proc")) {
    std::ifstream f(e.path() / "cmdline");
    const std::string cmd((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos) found.push_back(e.path());
  }
  return found;
}

// ProcessesOnDomain once it finds `count` processes, within a few seconds (else the
// last look). One look can miss a process: /proc/PID/cmdline reads empty while the
// kernel execs the child, from its switch to the new memory until it records where
// the arguments lie there (create_elf_tables), and a sanitized child is slow there.
std::vector<fs::path> ProcessesOnDomainOnce(int domain, size_t count) {
  std::vector<fs::path> found;
  for (int i = 0; i < 50; ++i) {
    found = ProcessesOnDomain(domain);
    if (found.size() == count) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return found;
}

// The Fast DDS shared-memory files (/dev/shm/fastrtps_*, fast_datasharing*) that the
// processes on the domain have mapped. Named semaphores (sem.*) are left out: Fast DDS
// keeps its port mutexes for the next process on purpose. (Counting all of /dev/shm
// before and after instead saw other tests' processes come and go.)
std::set<std::string> ShmMappedOnDomain(int domain) {
  std::set<std::string> files;
  for (const fs::path& proc : ProcessesOnDomain(domain)) {
    std::ifstream maps(proc / "maps");
    for (std::string line; std::getline(maps, line);) {
      const size_t at = line.find("/dev/shm/");
      if (at == std::string::npos) continue;
      const std::string path = line.substr(at);
      const std::string name = fs::path(path).filename().string();
      if (name.rfind("fastrtps", 0) == 0 || name.rfind("fast_datasharing", 0) == 0) files.insert(path);
    }
  }
  return files;
}

// The parameter: the demo's --transport.
class Demo : public IntegrationTest, public ::testing::WithParamInterface<const char*> {
 protected:
  Demo() : IntegrationTest(std::string("demo-") + GetParam()) {}
};

// Whether the demo prints the viewer's URL on a line of its own within 30 s.
bool PrintsUrlLine(TesseraProcess& demo, const std::string& url) {
  for (int i = 0; i < 300; ++i) {
    if (demo.out().find(url + "\n") != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

TEST_P(Demo, ServesItsWorldAndStopsCleanlyOnSigterm) {
  const fs::path& dir = dir_;
  const int domain = domain_id_;
  const int port = ClaimTestPort(20000, 20000);
  TesseraProcess demo("demo",
                      {"demo", "--port", std::to_string(port), "--domain", std::to_string(domain), "--transport",
                       GetParam()},
                      dir);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  ASSERT_TRUE(PrintsUrlLine(demo, url)) << "no URL line; stderr:\n" << demo.err();
  // Four simulated sensors feed fusion; the map grows.
  nlohmann::json st;
  for (int i = 0; i < 600; ++i) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status == 200) st = nlohmann::json::parse(r.body, nullptr, false);
    if (st.is_object() && st.value("sensors_seen", 0) == 4 && st["map"].value("known_cells", 0) > 10000) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(st.is_object());
  EXPECT_EQ(st["sensors_seen"], 4) << st.dump();
  EXPECT_GT(st["map"]["known_cells"].get<int>(), 10000) << st.dump();
  const HttpReply tile = HttpGet(port, "/tiles/0/0/0.png");
  EXPECT_EQ(tile.status, 200);
  EXPECT_EQ(tile.body.substr(1, 3), "PNG");
  EXPECT_EQ(ProcessesOnDomainOnce(domain, 7).size(), 7u);  // the demo, fusion, gateway, four lasers
  const std::set<std::string> shm = ShmMappedOnDomain(domain);
  if (std::string(GetParam()) == "shm") {
    EXPECT_FALSE(shm.empty());
  }

  EXPECT_EQ(demo.stop(), 0) << demo.err();
  EXPECT_NE(demo.err().find("all processes exited cleanly"), std::string::npos) << demo.err();
  EXPECT_EQ(ProcessesOnDomain(domain).size(), 0u);
  for (const std::string& path : shm) EXPECT_FALSE(fs::exists(path)) << path << " left behind";
}

INSTANTIATE_TEST_SUITE_P(Transports, Demo, ::testing::Values("udp", "shm"));

// The value of `option` on the command line of the process at `proc` (empty: none).
std::string OptionOf(const fs::path& proc, const std::string& option) {
  std::ifstream f(proc / "cmdline");
  std::vector<std::string> args;
  for (std::string a; std::getline(f, a, '\0');) args.push_back(a);
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == option) return args[i + 1];
  return {};
}

class DemoShards : public IntegrationTest {
 protected:
  DemoShards() : IntegrationTest("demo-shards") {}
};

// `--shards 2`: two fusion processes, `--shard 0/2` and `--shard 1/2`, which the
// gateway lists live, each fusing its part of the car park; every process runs with
// the demo's short-lease profile, a file that is gone once the demo has stopped all
// of them by itself at the end of --duration and said that all exited cleanly.
TEST_F(DemoShards, TwoShardsFuseAndTheDemoEndsCleanlyAfterItsDuration) {
  // Eight instrumented processes on two cores: under TSan the shards fused 8 and 2 of
  // 420 models in 20 s and their statuses stopped for 6 s, so "both fusing" is a
  // timing question there. The plain suite runs it; FusionShards.* runs two shards
  // under the sanitizers.
  if (const char* sanitizer = std::getenv("TESSERA_SANITIZER"))
    GTEST_SKIP() << "the sharded demo under the " << sanitizer << " sanitizer (the plain suite runs it)";
  const int domain = domain_id_;
  const int port = ClaimTestPort(20000, 20000);
  TesseraProcess demo("demo",
                      {"demo", "--shards", "2", "--duration", "30", "--port", std::to_string(port), "--domain",
                       std::to_string(domain)},
                      dir_);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  ASSERT_TRUE(PrintsUrlLine(demo, url)) << "no URL line; stderr:\n" << demo.err();
  // Counted once the demo says all are running, before --duration can begin to stop
  // them (the sensors first): on a slow (instrumented) run the shards fuse late.
  ASSERT_TRUE(WaitUntil(30.0, [&] { return demo.err().find("processes running on domain") != std::string::npos; }))
      << demo.err();
  const std::vector<fs::path> procs = ProcessesOnDomainOnce(domain, 8);
  EXPECT_EQ(procs.size(), 8u);  // the demo, two shards, the gateway, four lasers
  const auto both_fusing = [](const nlohmann::json& st) {
    if (!st.is_object() || !st.contains("fusion_shards") || st["fusion_shards"].size() != 2) return false;
    for (const nlohmann::json& s : st["fusion_shards"])
      if (!s.value("live", false) || s.value("samples_fused", 0) == 0) return false;
    return true;
  };
  nlohmann::json st;
  for (int i = 0; i < 150 && !both_fusing(st); ++i) {
    const HttpReply r = HttpGet(port, "/api/status");
    if (r.status == 200) st = nlohmann::json::parse(r.body, nullptr, false);
    if (!both_fusing(st)) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(both_fusing(st)) << st.dump(1) << "\nstderr:\n" << demo.err();
  EXPECT_EQ(st["fusion_shards"][0]["fusion_id"], "fusion-0-of-2");
  EXPECT_EQ(st["fusion_shards"][1]["fusion_id"], "fusion-1-of-2");
  for (const nlohmann::json& s : st["fusion_shards"]) EXPECT_EQ(s["count"], 2) << s.dump();
  std::set<std::string> shards, profiles;
  for (const fs::path& p : procs) {
    if (const std::string shard = OptionOf(p, "--shard"); !shard.empty()) shards.insert(shard);
    profiles.insert(OptionOf(p, "--profile"));  // the demo's own: none
  }
  EXPECT_EQ(shards, (std::set<std::string>{"0/2", "1/2"}));
  profiles.erase("");
  ASSERT_EQ(profiles.size(), 1u) << "every child with one profile";
  const std::string profile = *profiles.begin();
  EXPECT_TRUE(fs::exists(profile)) << profile;
  EXPECT_NE(ReadFile(profile).find("<leaseDuration><sec>2</sec>"), std::string::npos) << ReadFile(profile);

  EXPECT_EQ(demo.waitExit(60.0), 0) << demo.err();
  EXPECT_NE(demo.err().find("all processes exited cleanly"), std::string::npos) << demo.err();
  EXPECT_EQ(ProcessesOnDomain(domain).size(), 0u);
  EXPECT_FALSE(fs::exists(profile)) << profile << " left behind";
}

}  // namespace
}  // namespace tessera
