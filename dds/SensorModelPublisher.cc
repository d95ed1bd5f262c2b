#include "dds/SensorModelPublisher.h"

#include <algorithm>
#include <cstdio>
#include <thread>

#include "core/VehicleName.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorIdentity.h"
#include "core/Clock.h"

namespace tessera {
Expected<std::unique_ptr<SensorModelPublisher>> SensorModelPublisher::Create(DdsContext& ctx,
                                                                             const SensorModelPublisherOptions& o,
                                                                             std::stop_token stop) {
  auto p = Open(ctx, o, std::move(stop));
  if (!p) return p.error();
  (*p)->reportStart((*p)->waitForReader(o.wait_match_s));
  return p;
}

Expected<std::unique_ptr<SensorModelPublisher>> SensorModelPublisher::Open(DdsContext& ctx,
                                                                           const SensorModelPublisherOptions& o,
                                                                           std::stop_token stop) {
  // Under DDS Security the writer's partition names the sensor id, which the
  // identity's grant must allow and fusion checks every sample against
  // (dds/SensorIdentity.h); without it, the default partition.
  std::string partition;
  if (ctx.secured()) {
    auto p = SensorPartition(o.sensor_id);
    if (!p) return p.error();
    partition = std::move(*p);
  }
  if (o.wait_match_count < 1)
    return MakeError(ErrorKind::kInvalidArgument, "wait_match_count must be at least 1 (fusion readers)");
  if (!o.vehicle.empty())
    if (const std::string e = VehicleNameError(o.vehicle); !e.empty())
      return MakeError(ErrorKind::kInvalidArgument, "vehicle '" + o.vehicle + "' " + e);
  auto writer = ctx.createWriter(TopicKind::kSensorModel, SensorModelTypeSupport(), partition,
                                 o.vehicle.empty() ? std::string() : VehicleUserData(o.vehicle));
  if (!writer) return writer.error();
  return std::unique_ptr<SensorModelPublisher>(new SensorModelPublisher(o, *writer, std::move(stop)));
}

bool SensorModelPublisher::waitForReader(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    dds::PublicationMatchedStatus st;
    if (writer_->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK && st.current_count >= 0 &&
        static_cast<uint32_t>(st.current_count) >= o_.wait_match_count)
      return true;
    if (stop_.stop_requested() || std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void SensorModelPublisher::reportStart(bool matched) {
  // The times the drop lines give count from the start of publishing, not of the wait.
  start_ = std::chrono::steady_clock::now();
  if (stop_.stop_requested()) return;  // the process is ending, not publishing
  const char* role = o_.role.c_str();
  const char* id = o_.sensor_id.c_str();
  dds::PublicationMatchedStatus st;
  const int32_t count = writer_->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK ? st.current_count : 0;
  if (!matched && o_.wait_match_count == 1)
    std::fprintf(stderr, "tessera %s %s: no fusion process matched within %.0f s; publishing anyway\n", role, id,
                 o_.wait_match_s);
  else if (!matched)
    std::fprintf(stderr, "tessera %s %s: %d of %u fusion processes matched within %.0f s; publishing anyway\n", role,
                 id, count, o_.wait_match_count, o_.wait_match_s);
  else if (o_.wait_match_s > 0 && o_.wait_match_count == 1)
    std::fprintf(stderr, "tessera %s %s: a fusion process matched; publishing\n", role, id);
  else if (o_.wait_match_s > 0)
    std::fprintf(stderr, "tessera %s %s: %d fusion processes matched; publishing\n", role, id, count);
  // Discovery is two-sided: the writer may see the reader before the reader has
  // matched the writer, and a volatile reader drops what arrives before that; 300 ms
  // covers the gap on a loaded machine.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  start_ = std::chrono::steady_clock::now();
}

Status SensorModelPublisher::publish(SensorModelSample s) {
  s.sensor_id = o_.sensor_id;
  s.sequence = ++sequence_;
  if (o_.stamp == ModelStamp::kAtPublication) s.stamp_ns = WallClockNs();
  if (auto st = EncodeSensorModel(s, o_.codec, msg_); !st) return st;
  const char* role = o_.role.c_str();
  const char* id = o_.sensor_id.c_str();
  const char* reading = o_.reading.c_str();
  if (o_.policy == WritePolicy::kRetryUntilWritten) waitForFusion();
  for (int attempt = 0; !writer_->write(&msg_); ++attempt) {
    ++write_failures_;
    // One line per dropped reading (at most two a second: each write blocks first),
    // so a log shows when the link or fusion fell behind. A lossless replay blocks
    // whenever it runs ahead of fusion: that is its pacing, not a fault, so only the
    // first blocked reading says so (the wait at start-up for fusion to acknowledge);
    // the count is in writeFailures().
    const double t_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (o_.policy == WritePolicy::kDropOnTimeout)
      std::fprintf(stderr,
                   "tessera %s %s: %s %llu dropped at %.1f s: write timed out, the history is full of models "
                   "fusion has not acknowledged (%llu write timeouts so far)\n",
                   role, id, reading, static_cast<unsigned long long>(s.sequence), t_s,
                   static_cast<unsigned long long>(write_failures_));
    else if (attempt == 0 && ++blocked_readings_ == 1)
      std::fprintf(stderr,
                   "tessera %s %s: %s %llu waits at %.1f s for fusion to acknowledge the history (a fast "
                   "replay goes at fusion's pace: later waits are not reported)\n",
                   role, id, reading, static_cast<unsigned long long>(s.sequence), t_s);
    if (o_.policy == WritePolicy::kDropOnTimeout || stop_.stop_requested()) return OkStatus();
    // Retrying is not stopping: without this, 1 s of blocked writes (a killed fusion
    // still matched until its lease expires) marks the sensor stale at every fusion.
    writer_->assert_liveliness();
  }
  ++published_;
  return OkStatus();
}

// A lossless replay whose fusion went away would write into nothing (a reliable
// writer with no reader accepts every sample at once): while fusion restarts after
// a crash, wait for it instead. (While a killed fusion is still matched, until its
// participant lease expires, write() blocks on the full history and the retry loop
// in publish() waits the same way.) A replay that never had a fusion publishes
// anyway, as Create's message says.
void SensorModelPublisher::waitForFusion() {
  dds::PublicationMatchedStatus st;
  auto lost = [&] {
    return writer_->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK && st.current_count == 0 &&
           st.total_count > 0;
  };
  if (!lost() || stop_.stop_requested()) return;
  const char* role = o_.role.c_str();
  const char* id = o_.sensor_id.c_str();
  std::fprintf(stderr, "tessera %s %s: fusion went away: waiting for one to match (fast replay loses no %s)\n", role,
               id, o_.reading.c_str());
  while (!stop_.stop_requested() && lost()) {
    writer_->assert_liveliness();  // MANUAL_BY_TOPIC, 1 s lease: the process still runs
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!stop_.stop_requested())
    std::fprintf(stderr, "tessera %s %s: a fusion process matched: the replay goes on\n", role, id);
}

// Sensor models use MANUAL_BY_TOPIC liveliness with a 1 s lease (dds/DdsContext.cc),
// which a write asserts, so a sensor slower than 1 Hz (a log replayed at its
// recorded rate, a paced depth camera) would otherwise be reported dead between its
// readings. Liveliness then means "the process runs"; silence is judged separately
// by fusion against the sensor's own rate (fusion/SensorHealth.h).
void SensorModelPublisher::sleepUntil(std::chrono::steady_clock::time_point t) {
  auto last_assert = std::chrono::steady_clock::now();
  while (!stop_.stop_requested()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= t) break;
    if (now - last_assert >= std::chrono::milliseconds(250)) {
      writer_->assert_liveliness();
      last_assert = now;
    }
    std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(t - now, std::chrono::milliseconds(50)));
  }
}

void SensorModelPublisher::finish() {
  writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(stop_.stop_requested() ? 1 : 5, 0));
}

}  // namespace tessera
