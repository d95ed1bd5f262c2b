#include "tf/TransformHistory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/Check.h"

namespace tessera {

namespace {

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

std::string Seconds(int64_t ns) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f s", static_cast<double>(ns) * 1e-9);
  return text;
}

Error Fail(LookupFailure reason, LookupFailure* failure, const std::string& detail) {
  if (failure) *failure = reason;
  return MakeError(ErrorKind::kOutOfRange, std::string(ToString(reason)) + ": " + detail);
}

}  // namespace

Status TransformHistoryOptions::validate() const {
  // A day bounds the stamps' arithmetic far from overflow and any real tf history.
  if (!(history_s > 0.0 && history_s <= 86400.0))
    return MakeError(ErrorKind::kInvalidArgument, "history_s must be in ]0, 86400] s");
  if (!(max_gap_s > 0.0 && max_gap_s <= history_s))
    return MakeError(ErrorKind::kInvalidArgument, "max_gap_s must be in ]0, history_s] s");
  return OkStatus();
}

TransformHistory::TransformHistory(LinkKind kind, TransformHistoryOptions options)
    : kind_(kind), history_ns_(SecondsToNs(options.history_s)), max_gap_ns_(SecondsToNs(options.max_gap_s)) {
  TESSERA_CHECK(options.validate().ok());
}

Expected<InsertOutcome> TransformHistory::insert(const TransformSample& sample) {
  if (!(sample.stamp_ns >= -kMaxAbsStampNs && sample.stamp_ns <= kMaxAbsStampNs))
    return MakeError(ErrorKind::kOutOfRange,
                     "sample stamp " + std::to_string(sample.stamp_ns) + " ns is outside what a ROS time holds");
  if (kind_ == LinkKind::kStatic) {
    const InsertOutcome outcome = samples_.empty() ? InsertOutcome::kAdded : InsertOutcome::kReplacedSameStamp;
    samples_.assign(1, sample);
    return outcome;
  }
  if (!samples_.empty() && sample.stamp_ns < newestStampNs() - history_ns_)
    return MakeError(ErrorKind::kOutOfRange, "sample " + Seconds(newestStampNs() - sample.stamp_ns) +
                                                 " older than the newest, beyond the " + Seconds(history_ns_) +
                                                 " history");
  const auto at = std::lower_bound(samples_.begin(), samples_.end(), sample.stamp_ns,
                                   [](const TransformSample& s, int64_t t) { return s.stamp_ns < t; });
  if (at != samples_.end() && at->stamp_ns == sample.stamp_ns) {
    at->T_parent_child = sample.T_parent_child;
    return InsertOutcome::kReplacedSameStamp;
  }
  samples_.insert(at, sample);
  const int64_t keep_from_ns = newestStampNs() - history_ns_;
  while (samples_.front().stamp_ns < keep_from_ns) samples_.pop_front();
  return InsertOutcome::kAdded;
}

Expected<Transform3> TransformHistory::lookup(int64_t stamp_ns, LookupFailure* failure) const {
  TESSERA_CHECK(!samples_.empty());
  if (kind_ == LinkKind::kStatic) return samples_.front().T_parent_child;
  if (stamp_ns < -kMaxAbsStampNs)
    return Fail(LookupFailure::kStampTooOld, failure, "stamp before anything a ROS time holds");
  if (stamp_ns > kMaxAbsStampNs)
    return Fail(LookupFailure::kStampInFuture, failure, "stamp after anything a ROS time holds");
  if (stamp_ns < oldestStampNs())
    return Fail(LookupFailure::kStampTooOld, failure,
                Seconds(oldestStampNs() - stamp_ns) + " before the oldest sample (" + std::to_string(size()) +
                    " samples over " + Seconds(newestStampNs() - oldestStampNs()) + ")");
  if (stamp_ns > newestStampNs())
    return Fail(LookupFailure::kStampInFuture, failure,
                Seconds(stamp_ns - newestStampNs()) + " after the newest sample");
  // The first sample at or after the stamp; there is one, as stamp <= newest.
  const auto after = std::lower_bound(samples_.begin(), samples_.end(), stamp_ns,
                                      [](const TransformSample& s, int64_t t) { return s.stamp_ns < t; });
  if (after->stamp_ns == stamp_ns) return after->T_parent_child;
  const auto before = after - 1;  // exists, as stamp > oldest
  const int64_t span_ns = after->stamp_ns - before->stamp_ns;
  if (span_ns > max_gap_ns_)
    return Fail(
        LookupFailure::kGap, failure,
        "the neighbouring samples are " + Seconds(span_ns) + " apart, more than max_gap_s " + Seconds(max_gap_ns_));
  const double fraction = static_cast<double>(stamp_ns - before->stamp_ns) / static_cast<double>(span_ns);
  return Interpolate(before->T_parent_child, after->T_parent_child, fraction);
}

}  // namespace tessera
