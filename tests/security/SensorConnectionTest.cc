// A sensor's participant and writer (dds/SensorConnection.h): its options are
// checked; without DDS Security one participant waits the whole wait; under DDS
// Security a participant no fusion matched is made again every rehandshake_after_s
// until the wait is spent, the connection ends matched when a fusion reader appears
// after a re-creation, and a first participant whose authentication fails (an
// identity from another CA) is replaced by one that authenticates. A sensor told to
// wait for several fusion readers (a sharded fusion) waits for all of them.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "core/Clock.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorConnection.h"
#include "dds/SensorIdentity.h"
#include "security/SecurityTestSupport.h"
#include "support/TestIds.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

SensorConnectionOptions Options(double wait_match_s, double rehandshake_after_s) {
  SensorConnectionOptions o;
  o.publisher.role = "laser";
  o.publisher.sensor_id = "sensor-rehandshake";  // identity `sensor` may write sensor-*
  o.publisher.wait_match_s = wait_match_s;
  o.rehandshake_after_s = rehandshake_after_s;
  return o;
}

int MatchedReaders(SensorConnection& c) {
  dds::PublicationMatchedStatus st;
  c.publisher().writer().get_publication_matched_status(st);
  return st.current_count;
}

TEST(SensorConnectionOptions, RehandshakeAfterMustBeFiniteAndPositive) {
  EXPECT_TRUE(Options(30.0, 8.0).validate().ok());
  EXPECT_TRUE(SensorConnectionOptions{}.validate().ok());  // the defaults
  for (const double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()}) {
    const Status s = Options(30.0, bad).validate();
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument) << bad;
    EXPECT_NE(s.error().message.find("rehandshake_after_s"), std::string::npos) << s.error().message;
  }
}

TEST(SensorConnectionOptions, WaitMatchMustBeFiniteAndNotNegative) {
  EXPECT_TRUE(Options(0.0, 8.0).validate().ok());
  for (const double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    const Status s = Options(bad, 8.0).validate();
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.error().message.find("wait_match_s"), std::string::npos) << s.error().message;
  }
}

TEST(SensorConnectionOptions, InvalidOptionsMakeNoParticipant) {
  int made = 0;
  auto c = SensorConnection::Create(
      [&](int) -> Expected<std::unique_ptr<DdsContext>> {
        ++made;
        return MakeError(ErrorKind::kEnvironment, "not to be called");
      },
      Options(1.0, 0.0), std::stop_token());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_EQ(made, 0);
}

// Without security nothing is re-created, however short rehandshake_after_s is: the
// one participant waits all of wait_match_s, then publishes anyway.
TEST(SensorConnectionUnsecured, OneParticipantWaitsTheWholeWait) {
  DdsOptions dds;
  dds.domain_id = ClaimTestDomain();  // no fusion there
  dds.participant_name = "sensor-connection-test";
  int made = 0;
  const auto start = Clock::now();
  testing::internal::CaptureStderr();
  auto c = SensorConnection::Create(
      [&](int) {
        ++made;
        return DdsContext::Create(dds);
      },
      Options(1.0, 0.2), std::stop_token());
  const std::string err = testing::internal::GetCapturedStderr();
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_FALSE((*c)->context().secured());
  EXPECT_EQ((*c)->participantRecreations(), 0u) << err;
  EXPECT_EQ(made, 1);
  EXPECT_GE(SecondsSince(start), 1.0);
  EXPECT_EQ(err.find("re-creating"), std::string::npos) << err;
  EXPECT_NE(err.find("tessera laser sensor-rehandshake: no fusion process matched within 1 s; publishing anyway"),
            std::string::npos)
      << err;
}

TEST(SensorConnectionOptions, WaitMatchCountMustBeAtLeastOne) {
  DdsOptions dds;
  dds.domain_id = ClaimTestDomain();
  SensorConnectionOptions o = Options(0.0, 8.0);
  o.publisher.wait_match_count = 0;
  auto c = SensorConnection::Create(dds, o, std::stop_token());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(c.error().message.find("wait_match_count"), std::string::npos) << c.error().message;
}

// A sharded fusion: the sensor told to wait for two fusion readers waits on while
// only one matched (and says how many did), and stops waiting once both did.
TEST(SensorConnectionUnsecured, WaitsForAsManyFusionReadersAsItIsToldOf) {
  DdsOptions dds;
  dds.domain_id = ClaimTestDomain();
  dds.participant_name = "sensor-connection-count-test";
  std::vector<std::unique_ptr<DdsContext>> fusions;
  auto add_fusion = [&] {
    DdsOptions f = dds;
    f.participant_name = "fusion-" + std::to_string(fusions.size());
    auto ctx = DdsContext::Create(f);
    ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
    ASSERT_TRUE((*ctx)->createReader(TopicKind::kSensorModel, SensorModelTypeSupport()).ok());
    fusions.push_back(std::move(*ctx));
  };
  SensorConnectionOptions o = Options(3.0, 8.0);
  o.publisher.wait_match_count = 2;
  add_fusion();
  {
    // One of two: the whole wait (discovery on one host takes well under its 3 s, under TSan too), then
    // published anyway.
    const auto start = Clock::now();
    testing::internal::CaptureStderr();
    auto c = SensorConnection::Create(dds, o, std::stop_token());
    const std::string err = testing::internal::GetCapturedStderr();
    ASSERT_TRUE(c.ok()) << c.error().ToString();
    EXPECT_GE(SecondsSince(start), 3.0);
    EXPECT_EQ(MatchedReaders(**c), 1) << err;
    EXPECT_NE(err.find("tessera laser sensor-rehandshake: 1 of 2 fusion processes matched within 3 s; publishing "
                       "anyway"),
              std::string::npos)
        << err;
  }
  add_fusion();
  o.publisher.wait_match_s = 30.0;  // a bound only: both are there
  const auto start = Clock::now();
  testing::internal::CaptureStderr();
  auto c = SensorConnection::Create(dds, o, std::stop_token());
  const std::string err = testing::internal::GetCapturedStderr();
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_LT(SecondsSince(start), 30.0);
  EXPECT_EQ(MatchedReaders(**c), 2) << err;
  EXPECT_NE(err.find("tessera laser sensor-rehandshake: 2 fusion processes matched; publishing"), std::string::npos)
      << err;
}

class SecuredSensorConnection : public SecurityDirFixture {
 protected:
  DdsOptions Identity(const std::string& name, const fs::path& dir) const {
    DdsOptions o;
    o.domain_id = domain_id_;
    o.participant_name = "sensor-connection-" + name;
    o.security = {dir.string(), name};
    return o;
  }
  DdsOptions Sensor() const { return Identity("sensor", pki_); }
  // A secured reader of every sensor's models, as fusion's (dds/FusionNode.cc).
  void StartFusionReader() {
    auto ctx = DdsContext::Create(Identity("fusion", pki_));
    ASSERT_TRUE(ctx.ok()) << ctx.error().ToString();
    fusion_ = std::move(*ctx);
    auto r = fusion_->createReader(TopicKind::kSensorModel, SensorModelTypeSupport(), kAnySensorPartition);
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    reader_ = *r;
  }
  std::unique_ptr<DdsContext> fusion_;
  dds::DataReader* reader_ = nullptr;
};

// No fusion at all: a participant every rehandshake_after_s, each one destroyed
// cleanly, and the existing line once the wait is spent.
TEST_F(SecuredSensorConnection, WithoutFusionEachParticipantIsReplacedUntilTheWaitIsSpent) {
  int made = 0;
  const auto start = Clock::now();
  testing::internal::CaptureStderr();
  auto c = SensorConnection::Create(
      [&](int) {
        ++made;
        return DdsContext::Create(Sensor());
      },
      Options(3.0, 1.0), std::stop_token());
  const std::string err = testing::internal::GetCapturedStderr();
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_TRUE((*c)->context().secured());
  EXPECT_GE((*c)->participantRecreations(), 2u) << err;
  EXPECT_EQ(static_cast<uint64_t>(made), (*c)->participantRecreations() + 1);
  EXPECT_GE(SecondsSince(start), 3.0);
  EXPECT_NE(err.find("tessera laser sensor-rehandshake: attempt 1: no fusion matched within 1 s under DDS Security: "
                     "re-creating the participant for a fresh authentication handshake"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("attempt 2: no fusion matched"), std::string::npos) << err;
  EXPECT_NE(err.find("no fusion process matched within 3 s; publishing anyway"), std::string::npos) << err;
  EXPECT_EQ(MatchedReaders(**c), 0);
}

// A fusion reader that appears with the second participant (after the first
// re-creation): the connection ends matched, and the writer that stays delivers.
TEST_F(SecuredSensorConnection, FusionAppearingAfterARecreationIsMatched) {
  auto c = SensorConnection::Create(
      [&](int attempt) -> Expected<std::unique_ptr<DdsContext>> {
        if (attempt == 2) {
          StartFusionReader();
          if (reader_ == nullptr) return MakeError(ErrorKind::kEnvironment, "no fusion reader");
        }
        return DdsContext::Create(Sensor());
      },
      Options(30.0, 2.0), std::stop_token());
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  ASSERT_NE(reader_, nullptr);
  EXPECT_GE((*c)->participantRecreations(), 1u);
  ASSERT_GE(MatchedReaders(**c), 1) << "no fusion reader matched within 30 s";

  SensorModelSample s;
  s.model = PolarModel({-M_PI / 2, M_PI / 180, 180, M_PI / 180}, {0.0, 0.05, 100});
  s.model.at(0, 10) = 5.0f;
  ASSERT_TRUE((*c)->publisher().publish(s).ok());
  dds::WaitSet ws;
  reader_->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  ws.attach_condition(reader_->get_statuscondition());
  dds::ConditionSeq active;
  ASSERT_EQ(ws.wait(active, eprosima::fastrtps::Duration_t(10, 0)), ReturnCode_t::RETCODE_OK);
  msg::SensorModel got;
  dds::SampleInfo info;
  ASSERT_EQ(TakeNext(reader_, got, info), TakeResult::kSample);
  EXPECT_EQ(got.sensor_id(), "sensor-rehandshake");
}

// The failure the remedy is for, made deterministic: fusion is there from the start,
// and the first participant's authentication with it fails (its identity is from
// another CA, so fusion's validation of it fails, once: Fast DDS 2.9 does not try a
// participant again). That participant never matches; its replacement does.
TEST_F(SecuredSensorConnection, ParticipantWhoseAuthenticationFailedIsReplaced) {
  StartFusionReader();
  ASSERT_NE(reader_, nullptr);
  auto c = SensorConnection::Create(
      [&](int attempt) {
        return DdsContext::Create(attempt == 1 ? Identity("intruder", pki_ / "intruder") : Sensor());
      },
      Options(30.0, 2.0), std::stop_token());
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_GE((*c)->participantRecreations(), 1u);
  EXPECT_GE(MatchedReaders(**c), 1) << "no fusion reader matched within 30 s";
}

// A stop ends the wait of whichever participant is waiting, re-created or not, and
// no "publishing anyway" line follows.
TEST_F(SecuredSensorConnection, StopEndsTheWait) {
  std::stop_source stop;
  std::jthread stopper([&stop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    stop.request_stop();
  });
  const auto start = Clock::now();
  testing::internal::CaptureStderr();
  auto c = SensorConnection::Create(Sensor(), Options(60.0, 1.0), stop.get_token());
  const std::string err = testing::internal::GetCapturedStderr();
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_LT(SecondsSince(start), 20.0);
  EXPECT_GE((*c)->participantRecreations(), 1u) << err;
  EXPECT_EQ(err.find("publishing anyway"), std::string::npos) << err;
}

}  // namespace
}  // namespace tessera
