// DDS Security as deployed (SECURITY.md): real `tessera` processes with identities
// from a fresh test CA. (a) A secured laser, fusion and gateway fill the map.
// (b) Strangers, one with no security and one with a certificate from another CA,
// each run a real laser publishing well-formed sensor models and a real gateway
// reading tessera/grid: nothing of theirs is fused and they read nothing, while the
// authorised gateway does. (c) A valid identity without a publish grant on
// tessera/sensor_model is refused its writer; a revoked one is not heard. (d) On
// shared memory the payload is encrypted too: the segment files hold a sensor id
// in clear only without security.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <string_view>

#include "core/Clock.h"
#include "dds/SensorModelPublisher.h"
#include "security/SecurityTestSupport.h"

namespace tessera {
namespace {

using nlohmann::json;

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

class SecureDeployment : public SecurityDirFixture {
 protected:
  void SetUp() override {
    SecurityDirFixture::SetUp();
    std::printf("domain %s, files in %s\n", domain_.c_str(), dir_.c_str());
  }
  std::vector<std::string> Dds(std::vector<std::string> role_args) const {
    return Cat(std::move(role_args), {"--domain", domain_});
  }
  std::vector<std::string> Laser(const std::string& id, const std::vector<std::string>& extra) const {
    return Cat(Dds({"laser", "--source", "sim", "--sensor-id", id, "--rate-hz", "10"}), extra);
  }
  // Polls the gateway until pred(status) holds or timeout_s passes; the last status.
  json WaitStatus(int port, double timeout_s, const std::function<bool(const json&)>& pred) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json st;
    while (std::chrono::steady_clock::now() < end) {
      st = GatewayStatus(port);
      if (st.is_object() && pred(st)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return st;
  }
  static bool Filled(const json& st) {
    return st.value("samples_fused", 0) > 0 && st.value("grid_chunks_received", 0) > 0;
  }
};

// No domain the fixture claims can be silenced by another program's socket: a UDP
// socket bound without SO_REUSEADDR to a domain's discovery multicast port
// (7400 + 250 d) stops all discovery on it, with no error (tests/support/TestDomains.h),
// and the kernel hands out its ephemeral ports (every Fast DDS participant holds two,
// so a test of one domain can hold another's) from net.ipv4.ip_local_port_range.
// With the whole of 1..199, domains 102..199 were exposed: the cause of a
// StrangersAreNeitherFusedNorServed run in which nothing matched at all.
TEST(SecureDeploymentDomains, NoClaimableDomainHasItsDiscoveryPortInTheEphemeralRange) {
  const PortRange ephemeral = EphemeralPortRange();
  const DomainRange domains = SecurityDirFixture::Domains();
  ASSERT_GT(domains.count, 0);
  int exposed = 0;
  for (int d = domains.first; d < domains.first + domains.count; ++d)
    exposed += ephemeral.contains(SpdpMulticastPort(d)) ? 1 : 0;
  EXPECT_EQ(exposed, 0) << "of domains " << domains.first << ".." << domains.first + domains.count - 1
                        << ", with ephemeral ports " << ephemeral.first << "-" << ephemeral.last;
}

TEST_F(SecureDeployment, SecuredLaserFusionGatewayFillTheMap) {
  TesseraProcess fusion("fusion", Cat(Dds({"fusion"}), Identity("fusion")), dir_);
  TesseraProcess gateway("gateway", Cat(Dds({"gateway", "--port", "0"}), Identity("gateway")), dir_);
  const int port = GatewayPort(gateway, 30.0);
  ASSERT_GT(port, 0) << "gateway printed no URL; stderr:\n" << gateway.err();
  TesseraProcess laser("laser", Laser("sensor-secure", Cat({"--max-scans", "20"}, Identity("sensor"))), dir_);
  const json st = WaitStatus(port, 60.0, [](const json& s) { return s.value("samples_fused", 0) >= 20; });
  ASSERT_TRUE(st.is_object()) << gateway.err();
  EXPECT_EQ(st.value("samples_fused", 0), 20) << st.dump() << "\nfusion:\n" << fusion.err() << "\nlaser:\n" << laser.err();
  EXPECT_EQ(st.value("samples_rejected", -1), 0) << st.dump();
  EXPECT_EQ(SensorIds(st), std::vector<std::string>{"sensor-secure"}) << st.dump();
  const json filled = WaitStatus(port, 10.0, Filled);
  EXPECT_GT(filled.value("grid_chunks_received", 0), 0) << filled.dump();
  EXPECT_EQ(laser.waitExit(30.0), 0) << laser.err();
  EXPECT_TRUE(fusion.running()) << fusion.err();
}

TEST_F(SecureDeployment, StrangersAreNeitherFusedNorServed) {
  TesseraProcess fusion("fusion", Cat(Dds({"fusion"}), Identity("fusion")), dir_);
  TesseraProcess gateway("gateway", Cat(Dds({"gateway", "--port", "0"}), Identity("gateway")), dir_);
  // Readers of tessera/grid that should get nothing: no security, and another CA.
  TesseraProcess plain_gw("plain-gateway", Dds({"gateway", "--port", "0"}), dir_);
  TesseraProcess intruder_gw("intruder-gateway",
                             Cat(Dds({"gateway", "--port", "0"}), Identity("intruder", "intruder")), dir_);
  const int port = GatewayPort(gateway, 30.0), plain_port = GatewayPort(plain_gw, 30.0),
            intruder_port = GatewayPort(intruder_gw, 30.0);
  ASSERT_GT(port, 0) << gateway.err();
  ASSERT_GT(plain_port, 0) << plain_gw.err();
  ASSERT_GT(intruder_port, 0) << intruder_gw.err();

  // Writers of well-formed sensor models that should be heard by nobody.
  TesseraProcess plain("plain-laser", Laser("stranger-plain", {"--wait-match-s", "4"}), dir_);
  TesseraProcess intruder("intruder-laser",
                          Laser("stranger-ca", Cat({"--wait-match-s", "4"}, Identity("intruder", "intruder"))), dir_);
  TesseraProcess laser("laser", Laser("sensor-secure", Identity("sensor")), dir_);

  // The authorised reader gets the map...
  const json st = WaitStatus(port, 60.0, Filled);
  // When the secured laser matches no fusion in time, every process's log tells why:
  // the fixture prints them on a failure.
  ASSERT_TRUE(Filled(st)) << st.dump();
  // ...and the strangers' lasers, running beside it all along, matched no fusion.
  for (TesseraProcess* p : {&plain, &intruder}) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (p->err().find("no fusion process matched") == std::string::npos && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_NE(p->err().find("no fusion process matched"), std::string::npos) << p->err();
    EXPECT_TRUE(p->running()) << p->err();  // publishing (to nobody)
  }
  // Give the strangers' samples and the grid's transient-local history time to
  // arrive anywhere they could (the grid is published at 4 Hz).
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const json after = GatewayStatus(port);
  const std::vector<std::string> ids = SensorIds(after);
  EXPECT_EQ(ids, std::vector<std::string>{"sensor-secure"}) << after.dump();
  EXPECT_FALSE(Contains(ids, "stranger-plain"));
  EXPECT_FALSE(Contains(ids, "stranger-ca"));
  EXPECT_EQ(after.value("samples_rejected", -1), 0) << after.dump();  // nothing even reached validation
  // The gateway reports fusion's counters only once a fusion status has arrived,
  // and its own map's cell count (when it has a "map" object): none of either.
  for (const int p : {plain_port, intruder_port}) {
    const json s = GatewayStatus(p);
    ASSERT_TRUE(s.is_object());
    EXPECT_EQ(s.value("grid_chunks_received", 0), 0) << s.dump();
    EXPECT_EQ(s.value("samples_fused", 0), 0) << s.dump();  // no fusion status either
    EXPECT_TRUE(SensorIds(s).empty()) << s.dump();
    if (s.contains("map")) {
      EXPECT_EQ(s["map"].value("known_cells", -1), 0) << s.dump();
    }
  }
  if (after.contains("map")) {
    EXPECT_GT(after["map"].value("known_cells", 0), 0) << after.dump();
  }
  EXPECT_TRUE(fusion.running()) << fusion.err();
}

TEST_F(SecureDeployment, IdentityWithoutPublishGrantIsRefused) {
  TesseraProcess fusion("fusion", Cat(Dds({"fusion"}), Identity("fusion")), dir_);
  TesseraProcess gateway("gateway", Cat(Dds({"gateway", "--port", "0"}), Identity("gateway")), dir_);
  const int port = GatewayPort(gateway, 30.0);
  ASSERT_GT(port, 0) << gateway.err();
  TesseraProcess laser("laser", Laser("sensor-secure", Identity("sensor")), dir_);
  // "observer" has a valid certificate from the right CA, but its grant allows only
  // reading tessera/fusion_status: its participant joins, its writer is refused.
  TesseraProcess observer("observer-laser", Laser("observer-sensor", Identity("observer")), dir_);
  EXPECT_EQ(observer.waitExit(30.0), 2) << observer.err();
  EXPECT_NE(observer.err().find("cannot create DDS writer on tessera/sensor_model"), std::string::npos)
      << observer.err();
  const json st = WaitStatus(port, 60.0, Filled);
  ASSERT_TRUE(Filled(st)) << st.dump();
  EXPECT_EQ(SensorIds(st), std::vector<std::string>{"sensor-secure"}) << st.dump();
}

// A sensor whose certificate the CA revoked (identity_crl.pem given to fusion and
// the gateway; the sensor host, compromised, keeps its old files) is not heard.
TEST_F(SecureDeployment, RevokedSensorIsNotHeard) {
  const fs::path revoked = CopyOfPki("revoked");
  ASSERT_EQ(RevokeIdentity(revoked, "sensor"), "");
  auto with_crl = [&](const std::string& n) {
    return std::vector<std::string>{"--security-dir", revoked.string(), "--security-name", n};
  };
  TesseraProcess fusion("fusion", Cat(Dds({"fusion"}), with_crl("fusion")), dir_);
  TesseraProcess gateway("gateway", Cat(Dds({"gateway", "--port", "0"}), with_crl("gateway")), dir_);
  const int port = GatewayPort(gateway, 30.0);
  ASSERT_GT(port, 0) << gateway.err();
  TesseraProcess old("revoked-laser", Laser("sensor-revoked", Cat({"--wait-match-s", "4"}, Identity("sensor"))), dir_);
  TesseraProcess good("laser", Laser("sensor2-good", with_crl("sensor2")), dir_);
  const json st = WaitStatus(port, 60.0, Filled);
  ASSERT_TRUE(Filled(st)) << st.dump() << "\nfusion:\n" << fusion.err();
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (old.err().find("no fusion process matched") == std::string::npos && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_NE(old.err().find("no fusion process matched"), std::string::npos) << old.err();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const json after = GatewayStatus(port);
  EXPECT_EQ(SensorIds(after), std::vector<std::string>{"sensor2-good"}) << after.dump();
}

// A sensor identity may write only the sensor ids its grant binds to it (SECURITY.md,
// "Which sensor id a sensor identity may write"). Beside the honest laser of
// identity `sensor` (id sensor-a), identity `sensor2` writes models that claim
// sensor-a on the only writer it may have, its own sensor's (sensor2-b): fusion
// fuses every honest scan and rejects and counts every forged sample.
TEST_F(SecureDeployment, ImpersonatedSensorIdIsRejected) {
  constexpr int kScans = 20, kForged = 10;
  const fs::path stats = dir_ / "fusion-stats.json";
  TesseraProcess fusion("fusion", Cat(Dds({"fusion", "--stats-json", stats.string()}), Identity("fusion")), dir_);
  TesseraProcess gateway("gateway", Cat(Dds({"gateway", "--port", "0"}), Identity("gateway")), dir_);
  const int port = GatewayPort(gateway, 30.0);
  ASSERT_GT(port, 0) << gateway.err();
  TesseraProcess laser("laser", Laser("sensor-a", Cat({"--max-scans", std::to_string(kScans)}, Identity("sensor"))),
                       dir_);
  {
    DdsOptions o;
    o.domain_id = domain_id_;
    o.participant_name = "impersonator";
    o.security = {pki_.string(), "sensor2"};
    auto ctx = DdsContext::Create(o);
    ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
    SensorModelPublisherOptions po;
    po.role = "impersonator";
    po.sensor_id = "sensor2-b";
    po.wait_match_s = 30.0;
    auto pub = SensorModelPublisher::Create(**ctx, po, std::stop_token());
    ASSERT_TRUE(pub.ok()) << pub.error().ToString();
    dds::DataWriter& w = (*pub)->writer();
    ASSERT_TRUE(WaitForMatch(&w, 1, 1.0)) << "the impersonator matched no fusion";
    for (int i = 0; i < kForged; ++i) {
      SensorModelSample forged;
      forged.sensor_id = "sensor-a";
      forged.sequence = 1000 + i;  // above the honest laser's: fused unless refused
      forged.stamp_ns = WallClockNs();
      forged.model = PolarModel({-M_PI / 2, M_PI / 180, 180, M_PI / 180}, {0.0, 0.05, 100});
      forged.model.at(0, 10) = 5.0f;
      msg::SensorModel m;
      ASSERT_TRUE(EncodeSensorModel(forged, {}, m).ok());
      ASSERT_TRUE(w.write(&m));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    w.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  }
  EXPECT_EQ(laser.waitExit(30.0), 0) << laser.err();
  const json st = WaitStatus(port, 30.0, [&](const json& s) {
    return s.value("samples_fused", 0) + s.value("samples_rejected", 0) >= kScans + kForged;
  });
  EXPECT_EQ(st.value("samples_fused", 0), kScans) << st.dump();
  EXPECT_EQ(st.value("samples_rejected", 0), kForged) << st.dump();
  EXPECT_EQ(SensorIds(st), std::vector<std::string>{"sensor-a"}) << st.dump();
  ASSERT_EQ(fusion.stop(), 0) << fusion.err();
  std::ifstream in(stats);
  const json counters = json::parse(in, nullptr, false);
  ASSERT_TRUE(counters.is_object()) << "no stats file " << stats;
  EXPECT_EQ(counters.value("identity_mismatch", -1), kForged) << counters.dump();
  EXPECT_EQ(counters["sensors"]["sensor-a"].value("fused", 0), kScans) << counters.dump();
  EXPECT_NE(fusion.err().find("bound to sensor id 'sensor2-b'"), std::string::npos) << fusion.err();
}

// The Fast DDS shared-memory files that some processes have mapped (their
// /proc/PID/maps): each one's own segment, where its transport writes the messages
// it sends; the segments of the peers it reads; the ports. Only these can hold the
// processes' traffic, and stale segments of SIGKILLed processes of other tests
// (they pile up on a long-used machine) are left out.
class MappedSharedMemory {
 public:
  explicit MappedSharedMemory(const std::vector<pid_t>& pids) {
    std::set<std::string> paths;
    for (const pid_t pid : pids) {
      std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
      for (std::string line; std::getline(maps, line);) {
        const size_t at = line.find("/dev/shm/fastrtps_");
        if (at != std::string::npos) paths.insert(line.substr(at));
      }
    }
    for (const auto& p : paths) {
      const int fd = ::open(p.c_str(), O_RDONLY);
      if (fd < 0) continue;  // unlinked since (a process that exited)
      struct stat st {};
      if (::fstat(fd, &st) == 0 && st.st_size > 0) {
        void* at = ::mmap(nullptr, static_cast<size_t>(st.st_size), PROT_READ, MAP_SHARED, fd, 0);
        if (at != MAP_FAILED) maps_.push_back({p, static_cast<const char*>(at), static_cast<size_t>(st.st_size)});
      }
      ::close(fd);
    }
  }
  ~MappedSharedMemory() {
    for (const auto& m : maps_) ::munmap(const_cast<char*>(m.data), m.size);
  }
  MappedSharedMemory(const MappedSharedMemory&) = delete;
  MappedSharedMemory& operator=(const MappedSharedMemory&) = delete;

  bool Holds(const std::string& needle) const {
    return std::any_of(maps_.begin(), maps_.end(), [&](const Map& m) {
      return ::memmem(m.data, m.size, needle.data(), needle.size()) != nullptr;
    });
  }
  // A hash of the file at `path` (0 when it is not mapped here).
  size_t Digest(const std::string& path) const {
    for (const auto& m : maps_)
      if (m.path == path) return std::hash<std::string_view>{}(std::string_view(m.data, m.size));
    return 0;
  }
  std::string Describe() const {
    std::string s;
    for (const auto& m : maps_) s += "  " + m.path + " (" + std::to_string(m.size) + " bytes)\n";
    return s.empty() ? "  none\n" : s;
  }

 private:
  struct Map {
    std::string path;
    const char* data;
    size_t size;
  };
  std::vector<Map> maps_;
};

// The segment a process owns: Fast DDS holds its SEGMENT_el file open (and locked)
// for as long as the owner lives. "" when there is none.
std::string OwnSegment(pid_t pid) {
  const fs::path fds = "/proc/" + std::to_string(pid) + "/fd";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fds, ec)) {
    const std::string target = fs::read_symlink(e.path(), ec).string();
    if (target.rfind("/dev/shm/fastrtps_", 0) == 0 && target.size() > 3 &&
        target.compare(target.size() - 3, 3, "_el") == 0 && target.find("_port") == std::string::npos)
      return target.substr(0, target.size() - 3);
  }
  return "";
}

// Fast DDS encrypts before the transport, so shared memory carries ciphertext; the
// unsecured run is the control that shows the scan finds the id in clear.
//
// The id is in a segment only for a while: the sender reuses one buffer for each of
// its messages, and the heartbeat it sends after a sample overwrites the sample's
// start: the id shows in short windows, about one per scan, that a slow poll misses now
// and then. Both runs poll every millisecond for kPollS, and both check that the
// laser's own segment kept changing: its traffic went through shared memory, so the
// secured run's "not found" is not the result of a UDP fallback.
TEST_F(SecureDeployment, SharedMemoryCarriesCiphertext) {
  if (!fs::is_directory("/dev/shm")) GTEST_SKIP() << "needs /dev/shm";
  constexpr double kPollS = 4.0;
  for (const bool secured : {false, true}) {
    SCOPED_TRACE(secured ? "secured" : "plain");
    // A sensor id long enough that only the payload can hold it in clear (keys of
    // more than 16 bytes travel as an MD5 key hash).
    const std::string marker = std::string("sensor-shm-clear-text-marker-") + (secured ? "sec-" : "plain-") +
                               std::to_string(getpid()) + "-" + std::to_string(std::random_device{}());
    auto id = [&](const std::string& n) { return secured ? Identity(n) : std::vector<std::string>{}; };
    const std::string tag = secured ? "-sec" : "-plain";
    TesseraProcess fusion("fusion" + tag, Cat(Dds({"fusion", "--transport", "shm"}), id("fusion")), dir_);
    TesseraProcess gateway("gateway" + tag, Cat(Dds({"gateway", "--transport", "shm", "--port", "0"}), id("gateway")),
                           dir_);
    const int port = GatewayPort(gateway, 30.0);
    ASSERT_GT(port, 0) << gateway.err();
    TesseraProcess laser("laser" + tag, Laser(marker, Cat({"--transport", "shm"}, id("sensor"))), dir_);
    const json st = WaitStatus(port, 60.0, [](const json& s) { return s.value("samples_fused", 0) >= 10; });
    ASSERT_GE(st.value("samples_fused", 0), 10) << st.dump() << "\n" << fusion.err();
    ASSERT_TRUE(Contains(SensorIds(st), marker)) << st.dump();

    const std::string own = OwnSegment(laser.pid());
    ASSERT_NE(own, "") << "the laser owns no Fast DDS segment (no shared-memory transport?)";
    const MappedSharedMemory shm({laser.pid(), fusion.pid(), gateway.pid()});
    int polls = 0, polls_in_clear = 0, own_changes = 0;
    size_t last = shm.Digest(own);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kPollS);
    while (std::chrono::steady_clock::now() < end) {
      ++polls;
      polls_in_clear += shm.Holds(marker) ? 1 : 0;
      const size_t now = shm.Digest(own);
      own_changes += now != last ? 1 : 0;
      last = now;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const std::string summary = std::to_string(polls) + " polls in " + std::to_string(kPollS) +
                                " s: the id in clear in " + std::to_string(polls_in_clear) + ", the laser's segment " +
                                own + " changed in " + std::to_string(own_changes);
    std::printf("%s: %s\n", secured ? "secured" : "plain", summary.c_str());
    const std::string what = summary + "; segments:\n" + shm.Describe();  // the fixture prints the logs
    // At 10 scans/s the laser writes about 4 x 10 samples (and heartbeats) in the
    // window; 5 changes is a margin for a loaded machine.
    EXPECT_GE(own_changes, 5) << what;
    if (secured) {
      EXPECT_EQ(polls_in_clear, 0) << what;
    } else {
      EXPECT_GT(polls_in_clear, 0) << what;
    }
  }
}

}  // namespace
}  // namespace tessera
