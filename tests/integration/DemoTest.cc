// `tessera demo` as a user runs it: it prints the viewer URL on a line of its own,
// serves a map of its simulated world within a minute, and on SIGTERM every child
// ends and no shared-memory segment is left behind (also with the shm transport).
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"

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

TEST_P(Demo, ServesItsWorldAndStopsCleanlyOnSigterm) {
  const fs::path& dir = dir_;
  const int domain = domain_id_;
  const int port = ClaimTestPort(20000, 20000);
  TesseraProcess demo("demo",
                      {"demo", "--port", std::to_string(port), "--domain", std::to_string(domain), "--transport",
                       GetParam()},
                      dir);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  bool printed = false;
  for (int i = 0; i < 300 && !printed; ++i) {
    printed = demo.out().find(url + "\n") != std::string::npos;
    if (!printed) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(printed) << "no URL line; stderr:\n" << demo.err();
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
  EXPECT_EQ(ProcessesOnDomain(domain).size(), 7u);  // the demo, fusion, gateway, four lasers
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

}  // namespace
}  // namespace tessera
