// DDS Security in one participant (dds/DdsContext.h, SecurityOptions): the options
// are checked, the builtin plugins of Debian's Fast DDS really take the files, and
// they refuse what does not verify (a certificate from another CA, a governance
// document altered after signing).
#include <gtest/gtest.h>

#include <fstream>

#include "SensorModelPubSubTypes.h"
#include "dds/DdsContext.h"
#include "dds/SensorIdentity.h"
#include "dds/SensorModelPublisher.h"
#include "security/SecurityTestSupport.h"
#include "support/TestIds.h"

namespace tessera {
namespace {

class SecurityOptionsTest : public SecurityDirFixture {
 protected:
  DdsOptions Options(const fs::path& dir, const std::string& name) const {
    DdsOptions o;
    o.domain_id = ClaimTestDomain();
    o.participant_name = "security-options-test";
    o.security.dir = dir.string();
    o.security.name = name;
    return o;
  }
};

TEST_F(SecurityOptionsTest, DirAndNameComeTogether) {
  SecurityOptions s;
  EXPECT_TRUE(s.validate().ok());  // neither: no security
  s.dir = pki_.string();
  EXPECT_FALSE(s.validate().ok());
  s.dir.clear();
  s.name = "sensor";
  EXPECT_FALSE(s.validate().ok());
}

TEST_F(SecurityOptionsTest, NameCannotLeaveTheDirectory) {
  SecurityOptions s{pki_.string(), "../sensor"};
  const Status st = s.validate();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().ToString().find("../sensor"), std::string::npos) << st.error().ToString();
}

TEST_F(SecurityOptionsTest, MissingFileIsNamed) {
  auto ctx = DdsContext::Create(Options(pki_, "nobody"));
  ASSERT_FALSE(ctx.ok());
  EXPECT_NE(ctx.error().ToString().find("nobody.cert.pem"), std::string::npos) << ctx.error().ToString();
}

TEST_F(SecurityOptionsTest, ValidIdentityGivesASecureParticipant) {
  auto ctx = DdsContext::Create(Options(pki_, "fusion"));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  const auto qos = (*ctx)->participant()->get_qos();
  int sec = 0;
  for (const auto& p : qos.properties().properties()) {
    if (p.name() == "dds.sec.auth.plugin") {
      EXPECT_EQ(p.value(), "builtin.PKI-DH");
    }
    if (p.name() == "dds.sec.access.plugin") {
      EXPECT_EQ(p.value(), "builtin.Access-Permissions");
    }
    if (p.name() == "dds.sec.crypto.plugin") {
      EXPECT_EQ(p.value(), "builtin.AES-GCM-GMAC");
    }
    sec += p.name().rfind("dds.sec.", 0) == 0;
  }
  EXPECT_EQ(sec, 9);  // three plugins, six files
}

// The library checks the identity against identity_ca.pem itself: a certificate
// signed by another CA does not even make a local participant.
TEST_F(SecurityOptionsTest, CertificateFromAnotherCaIsRefused) {
  const fs::path mixed = CopyOfPki("mixed");
  fs::copy_file(pki_ / "intruder" / "intruder.cert.pem", mixed / "intruder.cert.pem");
  fs::copy_file(pki_ / "intruder" / "intruder.key.pem", mixed / "intruder.key.pem");
  auto ctx = DdsContext::Create(Options(mixed, "intruder"));
  ASSERT_FALSE(ctx.ok());
  EXPECT_NE(ctx.error().ToString().find("DDS Security identity 'intruder'"), std::string::npos)
      << ctx.error().ToString();
  // Its own, self-consistent set is accepted locally (others refuse it: the deployment test).
  auto own = DdsContext::Create(Options(pki_ / "intruder", "intruder"));
  EXPECT_TRUE(own.ok()) << own.error().ToString();
}

// A governance document altered after signing (protection switched off) is refused.
TEST_F(SecurityOptionsTest, AlteredGovernanceIsRefused) {
  const fs::path altered = CopyOfPki("altered");
  std::string text = ReadFile(altered / "governance.p7s");
  const std::string from = "<rtps_protection_kind>ENCRYPT</rtps_protection_kind>";
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  // Same length, so only the signature can tell.
  text.replace(at, from.size(), "<rtps_protection_kind>NONE   </rtps_protection_kind>");
  std::ofstream(altered / "governance.p7s", std::ios::trunc) << text;
  auto ctx = DdsContext::Create(Options(altered, "sensor"));
  EXPECT_FALSE(ctx.ok());
}

// A revoked identity (identity_crl.pem in the directory) no longer makes a
// participant; the CA's other identities still do.
TEST_F(SecurityOptionsTest, RevokedIdentityIsRefused) {
  const fs::path revoked = CopyOfPki("revoked");
  ASSERT_EQ(RevokeIdentity(revoked, "sensor"), "");
  ASSERT_TRUE(fs::exists(revoked / "identity_crl.pem"));
  auto ctx = DdsContext::Create(Options(revoked, "sensor"));
  EXPECT_FALSE(ctx.ok());
  auto other = DdsContext::Create(Options(revoked, "sensor2"));
  ASSERT_TRUE(other.ok()) << other.error().ToString();
  bool crl = false;
  for (const auto& p : (*other)->participant()->get_qos().properties().properties())
    crl |= p.name() == "dds.sec.auth.builtin.PKI-DH.identity_crl";
  EXPECT_TRUE(crl);
}

// One place for security: a profile that carries dds.sec.* properties is an error.
TEST_F(SecurityOptionsTest, ProfileCannotCarrySecurityProperties) {
  const fs::path profile = dir_ / "profile-with-security.xml";
  std::ofstream(profile) << R"(<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="with_security" is_default_profile="true">
    <rtps>
      <propertiesPolicy>
        <properties>
          <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
        </properties>
      </propertiesPolicy>
    </rtps>
  </participant>
</profiles>
)";
  DdsOptions o = Options(pki_, "sensor");
  o.profile_file = profile.string();
  auto ctx = DdsContext::Create(o);
  ASSERT_FALSE(ctx.ok());
  EXPECT_NE(ctx.error().ToString().find("--security-dir only"), std::string::npos) << ctx.error().ToString();
}

// A sensor identity's grant lets it publish sensor models only under its own ids
// (make-test-ca.sh: sensor2 and sensor2-*): the access-control plugin refuses a
// writer in another sensor's partition, in the default partition or in a wildcard
// one, so the partition a fusion sees is the one the grant allowed.
TEST_F(SecurityOptionsTest, SensorMayWriteOnlyUnderItsOwnIds) {
  auto ctx = DdsContext::Create(Options(pki_, "sensor2"));
  ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
  ASSERT_TRUE((*ctx)->secured());
  SensorModelPublisherOptions o;
  o.role = "laser";
  o.wait_match_s = 0.0;
  o.sensor_id = "sensor2-b";
  auto own = SensorModelPublisher::Create(**ctx, o, std::stop_token());
  ASSERT_TRUE(own.ok()) << own.error().ToString();
  o.sensor_id = "sensor-a";  // sensor's id
  auto other = SensorModelPublisher::Create(**ctx, o, std::stop_token());
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.error().ToString().find("cannot create DDS writer on tessera/sensor_model in partition "
                                          "tessera.sensor.sensor-a"),
            std::string::npos)
      << other.error().ToString();
  o.sensor_id = "sensor2-*";  // a pattern is not an id
  auto pattern = SensorModelPublisher::Create(**ctx, o, std::stop_token());
  ASSERT_FALSE(pattern.ok());
  EXPECT_NE(pattern.error().ToString().find("may not hold"), std::string::npos) << pattern.error().ToString();
  for (const std::string& partition : {std::string(), std::string(kAnySensorPartition), std::string("tessera.sensor.sensor-a")}) {
    auto w = (*ctx)->createWriter(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()), partition);
    EXPECT_FALSE(w.ok()) << "partition '" << partition << "' was allowed";
  }
}

}  // namespace
}  // namespace tessera
