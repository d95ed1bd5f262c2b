#pragma once
// Readings (scans, depth frames) waiting for the transforms of their stamp. A robot
// publishes tf at its own rate and the network reorders topics, so a scan often
// arrives before the transform that brackets its stamp; it waits, up to wait_s on the
// caller's clock, and is posed as soon as that transform is in. Readings leave in the
// order they came (a sensor's models must not go back in time): a waiting head holds
// the ones behind it, which are later still. Time is passed in, so that tests drive
// it; no thread, no DDS.
#include <chrono>
#include <cstddef>
#include <deque>
#include <optional>
#include <string>
#include <utility>

#include "core/Check.h"
#include "core/Expected.h"
#include "tf/SensorPoseLookup.h"

namespace tessera {

struct PoseWaitQueueOptions {
  double wait_s = 0.2;       // how long a reading may wait for its transforms
  size_t max_pending = 256;  // readings held at once; beyond, the oldest is given up
  Status validate() const {
    if (!(wait_s >= 0.0) || !(wait_s <= 60.0))
      return MakeError(ErrorKind::kInvalidArgument, "pose wait must be in [0, 60] s");
    if (max_pending < 1) return MakeError(ErrorKind::kInvalidArgument, "pose wait queue needs room for one reading");
    return OkStatus();
  }
};

template <class Reading>
class PoseWaitQueue {
 public:
  using Clock = std::chrono::steady_clock;

  explicit PoseWaitQueue(PoseWaitQueueOptions options) : o_(options) {
    TESSERA_CHECK(o_.validate().ok());
  }

  // Holds a reading taken at `now`. When the queue is full, the oldest reading is
  // given up first: on_failed(reading, result) with kNoTransform, "gave up".
  template <class OnFailed>
  void push(Reading reading, std::string sensor_frame, int64_t stamp_ns, Clock::time_point now, OnFailed&& on_failed) {
    if (pending_.size() >= o_.max_pending) {
      Pending oldest = std::move(pending_.front());
      pending_.pop_front();
      SensorPoseResult r;
      r.message = "gave up: more than " + std::to_string(o_.max_pending) + " readings waiting for transforms";
      on_failed(std::move(oldest.reading), r);
    }
    const auto wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.wait_s));
    pending_.push_back(Pending{std::move(reading), std::move(sensor_frame), stamp_ns, now, now + wait});
  }

  // Poses readings from the head, in order: on_posed(reading, result, waited) for each
  // posed one (waited: it was held past its first attempt, i.e. its transforms came
  // after it), on_failed(reading, result) for one that cannot be posed (tilted, a
  // stamp too old or in a gap, or one whose wait ran out at `now`). Stops at a head
  // that may still be posed before its deadline. `lookup(frame, stamp_ns)` returns a
  // SensorPoseResult.
  template <class Lookup, class OnPosed, class OnFailed>
  void drain(Clock::time_point now, Lookup&& lookup, OnPosed&& on_posed, OnFailed&& on_failed) {
    while (!pending_.empty()) {
      Pending& head = pending_.front();
      SensorPoseResult r = lookup(head.sensor_frame, head.stamp_ns);
      if (r.outcome == PoseOutcome::kPosed) {
        const bool waited = head.attempts > 0;
        Reading reading = std::move(head.reading);
        pending_.pop_front();
        on_posed(std::move(reading), r, waited);
        continue;
      }
      if (MayResolveLater(r) && now < head.deadline) {
        ++head.attempts;
        return;
      }
      Reading reading = std::move(head.reading);
      pending_.pop_front();
      on_failed(std::move(reading), r);
    }
  }

  // When the head's wait runs out (the latest the caller should drain again without
  // news); none when nothing waits.
  std::optional<Clock::time_point> nextDeadline() const {
    if (pending_.empty()) return std::nullopt;
    return pending_.front().deadline;
  }
  size_t size() const { return pending_.size(); }

 private:
  struct Pending {
    Reading reading;
    std::string sensor_frame;
    int64_t stamp_ns;
    Clock::time_point received;
    Clock::time_point deadline;
    int attempts = 0;
  };
  PoseWaitQueueOptions o_;
  std::deque<Pending> pending_;
};

}  // namespace tessera
