// The Fast DDS profiles in deploy/profiles/, loaded the way every Tessera process
// loads them (DdsContext::Create with --profile, or FASTRTPS_DEFAULT_PROFILES_FILE):
// the transports and discovery of the participant that results, and that two
// participants with the same profile really find each other (through a discovery
// server for the client profiles, through unicast peers for the locked-down one).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "SensorModelPubSubTypes.h"
#include "dds/DdsContext.h"
#include "support/TempDir.h"
#include "support/TestIds.h"
#include "support/TestProcess.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
namespace rtps = eprosima::fastdds::rtps;
using eprosima::fastrtps::rtps::DiscoveryProtocol_t;
using eprosima::fastrtps::rtps::IPLocator;

const std::string kProfiles = TESSERA_PROFILES_DIR;
constexpr uint32_t k4MiB = 4u << 20;
// This process's DDS domain (tests/support/TestIds.h).
int Domain() {
  static const int domain = ClaimTestDomain();  // one per test process
  return domain;
}

// Environment variables that change what Create does, cleared for each test.
class Profiles : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* v : {"FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_DISCOVERY_SERVER"}) {
      if (const char* old = std::getenv(v)) saved_.emplace_back(v, old);
      unsetenv(v);
    }
  }
  void TearDown() override {
    unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
    unsetenv("ROS_DISCOVERY_SERVER");
    for (auto& [k, v] : saved_) setenv(k.c_str(), v.c_str(), 1);
  }
  static DdsOptions With(const std::string& file, const std::string& name = "") {
    DdsOptions o;
    o.domain_id = Domain();
    o.profile_file = file.empty() ? "" : kProfiles + "/" + file;
    o.profile_name = name;
    return o;
  }
  std::vector<std::pair<std::string, std::string>> saved_;
};

template <class D>
std::vector<std::shared_ptr<D>> Descriptors(const dds::DomainParticipantQos& q) {
  std::vector<std::shared_ptr<D>> out;
  for (const auto& t : q.transport().user_transports)
    if (auto d = std::dynamic_pointer_cast<D>(t)) out.push_back(d);
  return out;
}

// A writer in `a` and a reader in `b` on the sensor-model topic: true once the
// writer has matched the reader (discovery both ways) within timeout_s.
bool Match(DdsContext& a, DdsContext& b, double timeout_s) {
  auto w = a.createWriter(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
  auto r = b.createReader(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
  EXPECT_TRUE(w.ok() && r.ok());
  return w.ok() && r.ok() && WaitForMatch(*w, 1, timeout_s);
}

// `fastdds discovery` on 127.0.0.1:port, in a process group of its own: the fastdds
// script leaves its fast-discovery-server child running when only the script is
// killed. Its logs are printed when the test failed.
class DiscoveryServer {
 public:
  explicit DiscoveryServer(int port)
      : server_("discovery-server", "fastdds", {"discovery", "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)},
                logs_.path(), {.own_process_group = true}) {}
  ~DiscoveryServer() {
    server_.stop();
    if (::testing::Test::HasFailure()) server_.printLogTails();
  }
  bool started() const { return server_.started(); }

 private:
  TempDir logs_{"tessera-discovery-server"};  // declared first: outlives the process
  TestProcess server_;
};

bool HaveFastddsTool() {
  for (const char* dir : {"/usr/bin", "/usr/local/bin"})
    if (fs::exists(fs::path(dir) / "fastdds") && fs::exists(fs::path(dir) / "fast-discovery-server")) return true;
  return false;
}

// First in this file: Fast DDS numbers the participants of a process 0, 1, 2, ...
// and never reuses a number, and unicast discovery probes only participants 0..15
// of each peer (maxInitialPeersRange), so this test must not come after a dozen
// participants made by the others when the whole binary runs in one process.
TEST_F(Profiles, LockedDownParticipantsMatchOverLoopbackPeers) {
  auto a = DdsContext::Create(With("locked-down.xml"));
  auto b = DdsContext::Create(With("locked-down.xml"));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(Match(**a, **b, 10.0));
}

TEST_F(Profiles, WithoutAProfileTheBuiltInUdpTransportStays) {
  auto ctx = DdsContext::Create(With(""));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  const dds::DomainParticipantQos q = (*ctx)->participant()->get_qos();
  EXPECT_EQ(q.name().to_string(), "tessera");
  EXPECT_FALSE(q.transport().use_builtin_transports);
  ASSERT_EQ(q.transport().user_transports.size(), 1u);
  auto udp = Descriptors<rtps::UDPv4TransportDescriptor>(q);
  ASSERT_EQ(udp.size(), 1u);
  EXPECT_EQ(udp[0]->sendBufferSize, k4MiB);
  EXPECT_EQ(udp[0]->receiveBufferSize, k4MiB);
  EXPECT_EQ(q.wire_protocol().builtin.discovery_config.discoveryProtocol, DiscoveryProtocol_t::SIMPLE);
}

TEST_F(Profiles, LanIsSharedMemoryAndUdpWithFourMiBBuffersAndMulticastDiscovery) {
  for (const std::string name : {"", "tessera-lan"}) {  // the file's default profile is tessera-lan
    auto ctx = DdsContext::Create(With("lan.xml", name));
    ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
    const dds::DomainParticipantQos q = (*ctx)->participant()->get_qos();
    EXPECT_EQ(q.name().to_string(), "tessera") << "the profile names no participant: Tessera's name stays";
    EXPECT_FALSE(q.transport().use_builtin_transports);
    EXPECT_EQ(q.transport().user_transports.size(), 2u);
    auto shm = Descriptors<rtps::SharedMemTransportDescriptor>(q);
    auto udp = Descriptors<rtps::UDPv4TransportDescriptor>(q);
    ASSERT_EQ(shm.size(), 1u);
    ASSERT_EQ(udp.size(), 1u);
    EXPECT_EQ(shm[0]->segment_size(), k4MiB);
    EXPECT_EQ(udp[0]->sendBufferSize, k4MiB);
    EXPECT_EQ(udp[0]->receiveBufferSize, k4MiB);
    EXPECT_TRUE(udp[0]->interfaceWhiteList.empty());
    EXPECT_EQ(q.transport().send_socket_buffer_size, k4MiB);
    EXPECT_EQ(q.transport().listen_socket_buffer_size, k4MiB);
    const auto& b = q.wire_protocol().builtin;
    EXPECT_EQ(b.discovery_config.discoveryProtocol, DiscoveryProtocol_t::SIMPLE);
    EXPECT_TRUE(b.discovery_config.m_DiscoveryServers.empty());
    // Nothing pinned: Fast DDS adds the SPDP multicast locator itself.
    EXPECT_TRUE(b.metatrafficUnicastLocatorList.empty());
    EXPECT_TRUE(b.metatrafficMulticastLocatorList.empty());
    EXPECT_TRUE(b.initialPeersList.empty());
  }
}

TEST_F(Profiles, LanParticipantsMatch) {
  auto a = DdsContext::Create(With("lan.xml"));
  auto b = DdsContext::Create(With("lan.xml"));
  ASSERT_TRUE(a.ok() && b.ok());
  // Multicast discovery on one host takes well under a second; 10 s covers a loaded CI machine.
  EXPECT_TRUE(Match(**a, **b, 10.0));
}

TEST_F(Profiles, TheEnvironmentVariableIsTheFallbackAsInAnyFastDdsProgram) {
  setenv("FASTRTPS_DEFAULT_PROFILES_FILE", (kProfiles + "/lan.xml").c_str(), 1);
  auto ctx = DdsContext::Create(With(""));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  const dds::DomainParticipantQos q = (*ctx)->participant()->get_qos();
  EXPECT_EQ(Descriptors<rtps::SharedMemTransportDescriptor>(q).size(), 1u) << "lan.xml was not applied";
  // An explicit profile file wins over the variable.
  auto locked = DdsContext::Create(With("locked-down.xml"));
  ASSERT_TRUE(locked.ok()) << locked.error().ToString();
  EXPECT_TRUE(Descriptors<rtps::SharedMemTransportDescriptor>((*locked)->participant()->get_qos()).empty());
}

TEST_F(Profiles, DiscoveryServerClientUsesTheDocumentedDefaultServer) {
  auto ctx = DdsContext::Create(With("discovery-server.xml"));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  const dds::DomainParticipantQos q = (*ctx)->participant()->get_qos();
  const auto& dc = q.wire_protocol().builtin.discovery_config;
  EXPECT_EQ(dc.discoveryProtocol, DiscoveryProtocol_t::CLIENT);
  ASSERT_EQ(dc.m_DiscoveryServers.size(), 1u);
  const auto& server = dc.m_DiscoveryServers.front();
  std::ostringstream prefix;
  prefix << server.guidPrefix;
  EXPECT_EQ(prefix.str(), "44.53.00.5f.45.50.52.4f.53.49.4d.41") << "the prefix of `fastdds discovery -i 0`";
  ASSERT_EQ(server.metatrafficUnicastLocatorList.size(), 1u);
  const auto& loc = *server.metatrafficUnicastLocatorList.begin();
  EXPECT_EQ(IPLocator::toIPv4string(loc), "127.0.0.1");
  EXPECT_EQ(loc.port, 11811u);
  // UDP only, 4 MiB buffers.
  EXPECT_FALSE(q.transport().use_builtin_transports);
  ASSERT_EQ(q.transport().user_transports.size(), 1u);
  auto udp = Descriptors<rtps::UDPv4TransportDescriptor>(q);
  ASSERT_EQ(udp.size(), 1u);
  EXPECT_EQ(udp[0]->sendBufferSize, k4MiB);
  EXPECT_EQ(udp[0]->receiveBufferSize, k4MiB);
}

// The environment profile: clients of the server named in ROS_DISCOVERY_SERVER.
// Without a server they must not find each other (no multicast fallback while
// the variable is set); with one they match.
TEST_F(Profiles, DiscoveryServerClientsMatchOnlyThroughTheServer) {
  if (!HaveFastddsTool()) GTEST_SKIP() << "needs fastdds and fast-discovery-server (Debian package fastdds-tools)";
  const int port = ClaimTestPort(11900, 90);
  setenv("ROS_DISCOVERY_SERVER", ("127.0.0.1:" + std::to_string(port)).c_str(), 1);
  {
    auto a = DdsContext::Create(With("discovery-server.xml", "tessera-discovery-env"));
    auto b = DdsContext::Create(With("discovery-server.xml", "tessera-discovery-env"));
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ((*a)->participant()->get_qos().wire_protocol().builtin.discovery_config.discoveryProtocol,
              DiscoveryProtocol_t::SIMPLE)
        << "Fast DDS turns SIMPLE into CLIENT only below the DDS QoS, when ROS_DISCOVERY_SERVER is set";
    // Simple discovery on one host matches in well under a second: 3 s without a
    // match shows multicast is off.
    EXPECT_FALSE(Match(**a, **b, 3.0)) << "matched without a discovery server: the clients used multicast";
  }
  DiscoveryServer server(port);
  ASSERT_TRUE(server.started());
  auto a = DdsContext::Create(With("discovery-server.xml", "tessera-discovery-env"));
  auto b = DdsContext::Create(With("discovery-server.xml", "tessera-discovery-env"));
  ASSERT_TRUE(a.ok() && b.ok());
  // How long clients take to match through the server: docs/deploy.md, "Discovery server".
  EXPECT_TRUE(Match(**a, **b, 15.0)) << "no match through the discovery server at 127.0.0.1:" << port;
}

TEST_F(Profiles, LockedDownIsUdpOnWhitelistedInterfacesWithUnicastPeersOnly) {
  auto ctx = DdsContext::Create(With("locked-down.xml"));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  const dds::DomainParticipantQos q = (*ctx)->participant()->get_qos();
  EXPECT_FALSE(q.transport().use_builtin_transports) << "shared memory would bypass the whitelist";
  ASSERT_EQ(q.transport().user_transports.size(), 1u);
  auto udp = Descriptors<rtps::UDPv4TransportDescriptor>(q);
  ASSERT_EQ(udp.size(), 1u);
  EXPECT_EQ(udp[0]->interfaceWhiteList, std::vector<std::string>{"127.0.0.1"});
  EXPECT_EQ(udp[0]->maxInitialPeersRange, 16u);
  EXPECT_EQ(udp[0]->sendBufferSize, k4MiB);
  const auto& b = q.wire_protocol().builtin;
  EXPECT_EQ(b.discovery_config.discoveryProtocol, DiscoveryProtocol_t::SIMPLE);
  EXPECT_TRUE(b.metatrafficMulticastLocatorList.empty());
  ASSERT_EQ(b.metatrafficUnicastLocatorList.size(), 1u);
  EXPECT_EQ(IPLocator::toIPv4string(*b.metatrafficUnicastLocatorList.begin()), "127.0.0.1");
  ASSERT_EQ(b.initialPeersList.size(), 1u);
  EXPECT_EQ(IPLocator::toIPv4string(*b.initialPeersList.begin()), "127.0.0.1");
  ASSERT_EQ(q.wire_protocol().default_unicast_locator_list.size(), 1u);
  EXPECT_TRUE(q.wire_protocol().default_multicast_locator_list.empty());
}

TEST_F(Profiles, AMissingFileIsAnEnvironmentErrorNamingIt) {
  DdsOptions o = With("");
  o.profile_file = "/nonexistent/tessera-profile.xml";
  auto ctx = DdsContext::Create(o);
  ASSERT_FALSE(ctx.ok());
  EXPECT_EQ(ctx.error().kind, ErrorKind::kEnvironment);
  EXPECT_NE(ctx.error().message.find(o.profile_file), std::string::npos) << ctx.error().message;
  // The same through the environment variable.
  setenv("FASTRTPS_DEFAULT_PROFILES_FILE", o.profile_file.c_str(), 1);
  auto env = DdsContext::Create(With(""));
  ASSERT_FALSE(env.ok());
  EXPECT_EQ(env.error().kind, ErrorKind::kEnvironment);
  EXPECT_NE(env.error().message.find(o.profile_file), std::string::npos) << env.error().message;
}

TEST_F(Profiles, AFileThatIsNotAProfileIsAnEnvironmentErrorNamingIt) {
  const fs::path bad = fs::temp_directory_path() / ("tessera-bad-profile-" + std::to_string(getpid()) + ".xml");
  std::ofstream(bad) << "<dds><profiles><participant profile_name=\"x\"><rtps><oops></profiles>\n";
  DdsOptions o = With("");
  o.profile_file = bad.string();
  auto ctx = DdsContext::Create(o);
  fs::remove(bad);
  ASSERT_FALSE(ctx.ok());
  EXPECT_EQ(ctx.error().kind, ErrorKind::kEnvironment);
  EXPECT_NE(ctx.error().message.find(bad.string()), std::string::npos) << ctx.error().message;
}

TEST_F(Profiles, AnUnknownProfileNameIsAnEnvironmentErrorNamingIt) {
  auto ctx = DdsContext::Create(With("lan.xml", "no-such-profile"));
  ASSERT_FALSE(ctx.ok());
  EXPECT_EQ(ctx.error().kind, ErrorKind::kEnvironment);
  EXPECT_NE(ctx.error().message.find("no-such-profile"), std::string::npos) << ctx.error().message;
  EXPECT_NE(ctx.error().message.find("lan.xml"), std::string::npos) << ctx.error().message;
}

}  // namespace
}  // namespace tessera
