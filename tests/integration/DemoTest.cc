// `tessera demo` as a user runs it: it prints the viewer URL on a line of its own,
// serves a map of its simulated world within a minute, and on SIGTERM every child
// ends and no shared-memory segment is left behind (also with the shm transport).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "integration/IntegrationSupport.h"

namespace tessera {
namespace {

// Processes whose command line carries "--domain D": the demo's children.
int ProcessesOnDomain(int domain) {
  int n = 0;
  const std::string needle = std::string("--domain") + '\0' + std::to_string(domain) + '\0';
  for (const auto& e : fs::directory_iterator("/proc")) {
    std::ifstream f(e.path() / "cmdline");
    std::string cmd((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos) ++n;
  }
  return n;
}

int ShmSegments() {
  int n = 0;
  for (const auto& e : fs::directory_iterator("/dev/shm"))
    if (e.path().filename().string().rfind("fastrtps", 0) == 0 || e.path().filename().string().rfind("fast_datasharing", 0) == 0)
      ++n;
  return n;
}

class Demo : public ::testing::TestWithParam<const char*> {};

TEST_P(Demo, ServesItsWorldAndStopsCleanlyOnSigterm) {
  const fs::path dir = fs::temp_directory_path() / ("tessera-demo-" + std::to_string(getpid()) + GetParam());
  fs::create_directories(dir);
  const int domain = TestDomain(std::string(GetParam()) == "udp" ? 190 : 192);
  const int port = 20000 + static_cast<int>(getpid() % 20000) + (std::string(GetParam()) == "udp" ? 0 : 1);
  const int shm_before = ShmSegments();
  Proc demo("demo", {"demo", "--port", std::to_string(port), "--domain", std::to_string(domain), "--transport", GetParam()},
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
  EXPECT_EQ(ProcessesOnDomain(domain), 7);  // the demo, fusion, gateway, four lasers

  EXPECT_EQ(demo.stop(), 0) << demo.err();
  EXPECT_NE(demo.err().find("all processes exited cleanly"), std::string::npos) << demo.err();
  EXPECT_EQ(ProcessesOnDomain(domain), 0);
  EXPECT_EQ(ShmSegments(), shm_before);
  if (!HasFailure()) fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Transports, Demo, ::testing::Values("udp", "shm"));

}  // namespace
}  // namespace tessera
