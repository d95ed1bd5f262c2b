#pragma once
// A fresh test PKI per test (deploy/security/make-test-ca.sh into a temp dir, never
// the repository) and the gateway helpers the DDS Security tests share.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <thread>

#include "integration/GatewayHttp.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/TestDomains.h"

namespace tessera {

// Runs make-test-ca.sh into `dir`; empty on success, else why (openssl missing: skip).
inline std::string MakeTestPki(const fs::path& dir) {
  if (std::system("command -v openssl >/dev/null 2>&1") != 0) return "openssl is not installed";
  const std::string cmd = std::string("bash '") + TESSERA_MAKE_TEST_CA + "' '" + dir.string() + "' >'" +
                          (dir.parent_path() / "make-test-ca.log").string() + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) return "make-test-ca.sh failed: see " + (dir.parent_path() / "make-test-ca.log").string();
  return {};
}

// Revokes identity `name` in the PKI at `dir` (make-test-ca.sh --revoke); empty on success.
inline std::string RevokeIdentity(const fs::path& dir, const std::string& name) {
  const std::string cmd = std::string("bash '") + TESSERA_MAKE_TEST_CA + "' '" + dir.string() + "' --revoke " + name +
                          " >>'" + (dir.parent_path() / "make-test-ca.log").string() + "' 2>&1";
  return std::system(cmd.c_str()) == 0 ? std::string() : "make-test-ca.sh --revoke " + name + " failed";
}

// The integration fixture (temp dir, claimed domain, the logs' ends printed on a
// failure) with a fresh PKI in dir_/pki.
class SecurityDirFixture : public IntegrationTest {
 public:
  // The domains the fixture claims from: those whose discovery port no other
  // program's socket can hold by chance (tests/support/TestDomains.h).
  static DomainRange Domains() { return SafeTestDomains(); }

 protected:
  SecurityDirFixture() : IntegrationTest("security") {}
  void SetUp() override {
    IntegrationTest::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    // In place of the integration fixture's domain (which stays claimed until the
    // test process exits; harmless).
    const DomainRange r = Domains();
    domain_id_ = ClaimTestId("domain", r.first, r.count);
    domain_ = std::to_string(domain_id_);
    pki_ = dir_ / "pki";
    if (const std::string why = MakeTestPki(pki_); !why.empty()) FAIL() << why;
  }
  // On a failure, who still holds the domain's discovery port once the test's own
  // processes are gone: a socket there (another program's, or another test's
  // process) silences the domain (tests/support/TestDomains.h); none points at a
  // failure between the test's own participants.
  void TearDown() override {
    if (HasFailure() && domain_id_ > 0) {
      const std::string port = ":" + std::to_string(SpdpMulticastPort(domain_id_)) + " ";
      std::string holders;
      if (FILE* ss = ::popen("ss -uanp 2>/dev/null", "r")) {
        char line[512];
        while (std::fgets(line, sizeof line, ss) != nullptr)
          if (std::string_view(line).find(port) != std::string_view::npos) holders += line;
        ::pclose(ss);
      }
      std::printf("UDP sockets on domain %d's discovery port%s:\n%s", domain_id_, port.c_str(),
                  holders.empty() ? "  none\n" : holders.c_str());
    }
    IntegrationTest::TearDown();
  }
  // The --security-dir/--security-name arguments for identity `name` in `sub` ("" or "intruder").
  std::vector<std::string> Identity(const std::string& name, const std::string& sub = "") const {
    return {"--security-dir", (sub.empty() ? pki_ : pki_ / sub).string(), "--security-name", name};
  }
  // A copy of the PKI (dir_/leaf) that a test may alter.
  fs::path CopyOfPki(const std::string& leaf) const {
    const fs::path copy = dir_ / leaf;
    fs::copy(pki_, copy, fs::copy_options::recursive);
    return copy;
  }
  fs::path pki_;
};

inline std::vector<std::string> Cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The port a gateway printed on its URL line: GatewayPort (integration/GatewayHttp.h).

inline nlohmann::json GatewayStatus(int port) {
  const HttpReply r = HttpGet(port, "/api/status");
  if (r.status != 200) return {};
  return nlohmann::json::parse(r.body, nullptr, false);
}

// The sensor ids fusion reports (through the gateway's /api/status).
inline std::vector<std::string> SensorIds(const nlohmann::json& st) {
  std::vector<std::string> ids;
  if (st.is_object() && st.contains("sensors"))
    for (const auto& s : st["sensors"]) ids.push_back(s.value("sensor_id", ""));
  return ids;
}

}  // namespace tessera
