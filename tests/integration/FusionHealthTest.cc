// Health of many sensors, end to end: a fusion process and simulated laser
// processes on loopback DDS. A sensor killed with SIGKILL is reported stale on
// tessera/sensor_status within 2 s (DDS liveliness, 1 s lease) while the other
// sensor keeps being fused; sensors join, leave and come back mid-run.
#include <gtest/gtest.h>

#include <map>

#include "StatusPubSubTypes.h"
#include "dds/DdsContext.h"
#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"
#include "support/WaitUntil.h"

namespace tessera {
namespace {

// The latest tessera/sensor_status of every sensor, as a DDS tool would see it.
class SensorStatusWatch {
 public:
  explicit SensorStatusWatch(int domain) {
    DdsOptions o;
    o.domain_id = domain;
    auto ctx = DdsContext::Create(o);
    EXPECT_TRUE(ctx.ok());
    if (!ctx.ok()) return;
    ctx_ = std::move(*ctx);
    auto r = ctx_->createReader(TopicKind::kSensorStatus, dds::TypeSupport(new msg::SensorStatusPubSubType()));
    EXPECT_TRUE(r.ok());
    if (r.ok()) reader_ = *r;
  }
  void poll() {
    if (reader_ == nullptr) return;
    msg::SensorStatus s;
    dds::SampleInfo info;
    while (TakeNext(reader_, s, info) == TakeResult::kSample) latest_[s.sensor_id().to_string()] = s.stat();
  }
  bool has(const std::string& id) {
    poll();
    return latest_.count(id) > 0;
  }
  msg::SensorStat get(const std::string& id) {
    poll();
    return latest_.count(id) ? latest_[id] : msg::SensorStat();
  }
  bool liveAndFused(const std::string& id, uint64_t min_fused) {
    const msg::SensorStat s = get(id);
    return has(id) && !s.stale() && s.samples_fused() >= min_fused;
  }

 private:
  std::unique_ptr<DdsContext> ctx_;
  dds::DataReader* reader_ = nullptr;
  std::map<std::string, msg::SensorStat> latest_;
};

class FusionHealth : public IntegrationTest {
 protected:
  FusionHealth() : IntegrationTest("fusion-health") {}
  std::unique_ptr<TesseraProcess> Laser(const std::string& id, int corner) {
    return std::make_unique<TesseraProcess>(id, std::vector<std::string>{"laser", "--source", "sim", "--corner",
                                                                         std::to_string(corner), "--sensor-id", id,
                                                                         "--rate-hz", "5", "--domain", domain_},
                                            dir_);
  }
};

TEST_F(FusionHealth, AKilledSensorIsStaleWithinTwoSecondsWhileTheOtherIsStillFused) {
  TesseraProcess fusion("fusion", {"fusion", "--domain", domain_, "--status-hz", "5"}, dir_);
  SensorStatusWatch watch(domain_id_);
  auto left = Laser("left", 0);
  auto right = Laser("right", 3);
  ASSERT_TRUE(WaitUntil(60.0, [&] { return watch.liveAndFused("left", 3) && watch.liveAndFused("right", 3); }))
      << "fusion stderr:\n" << fusion.err() << "\nright stderr:\n" << right->err();

  const auto t_kill = std::chrono::steady_clock::now();
  right->kill9();
  ASSERT_TRUE(WaitUntil(5.0, [&] { return watch.get("right").stale(); })) << fusion.err();
  const double detected_s = SecondsSince(t_kill);
  std::printf("SIGKILLed sensor reported stale after %.2f s\n", detected_s);
  EXPECT_LE(detected_s, 2.0) << fusion.err();
  // Silence (1 s) may flag it first; DDS liveliness (1 s lease) follows.
  EXPECT_TRUE(WaitUntil(10.0, [&] { return !watch.get("right").alive(); }));
  const double liveliness_s = SecondsSince(t_kill);
  std::printf("SIGKILLed sensor's DDS liveliness lost after %.2f s\n", liveliness_s);
  EXPECT_LE(liveliness_s, 2.0) << "liveliness not lost within 2 s; fusion stderr:\n" << fusion.err();

  // The other sensor goes on being fused (5 Hz: 5 more within ~1 s; 3 s allow for load).
  const uint64_t left_before = watch.get("left").samples_fused();
  EXPECT_TRUE(WaitUntil(3.0, [&] { return watch.get("left").samples_fused() >= left_before + 5; })) << fusion.err();
  EXPECT_FALSE(watch.get("left").stale());
  EXPECT_TRUE(watch.get("right").stale());
  EXPECT_TRUE(fusion.running());
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
}

TEST_F(FusionHealth, SensorsJoinLeaveAndComeBackMidRun) {
  TesseraProcess fusion("fusion", {"fusion", "--domain", domain_, "--status-hz", "5"}, dir_);
  SensorStatusWatch watch(domain_id_);
  auto a = Laser("a", 0);
  ASSERT_TRUE(WaitUntil(60.0, [&] { return watch.liveAndFused("a", 3); })) << fusion.err();
  EXPECT_FALSE(watch.has("b"));

  auto b = Laser("b", 2);  // joins mid-run
  ASSERT_TRUE(WaitUntil(30.0, [&] { return watch.liveAndFused("b", 3); })) << fusion.err() << b->err();

  EXPECT_EQ(b->stop(), 0) << b->err();  // leaves cleanly: its writer is deleted
  const auto t_leave = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitUntil(5.0, [&] { return watch.get("b").stale(); })) << fusion.err();
  EXPECT_LE(SecondsSince(t_leave), 2.0);
  const uint64_t a_before = watch.get("a").samples_fused();
  EXPECT_TRUE(WaitUntil(3.0, [&] { return watch.get("a").samples_fused() >= a_before + 5; }));

  const uint64_t b_fused = watch.get("b").samples_fused();
  b = Laser("b", 2);  // comes back: a new process, sequence numbers from 1 again
  ASSERT_TRUE(WaitUntil(30.0, [&] { return watch.liveAndFused("b", b_fused + 3); })) << fusion.err() << b->err();
  EXPECT_FALSE(watch.get("a").stale());
  EXPECT_EQ(watch.get("b").samples_rejected(), 0u);  // the restart at sequence 1 is not "out of order"
  EXPECT_EQ(fusion.stop(), 0) << fusion.err();
}

}  // namespace
}  // namespace tessera
