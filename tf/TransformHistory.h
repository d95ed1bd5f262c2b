#pragma once
// The transforms of one parent/child link over time, as tf2 keeps them: a dynamic link
// holds time-ordered samples over a retention window and answers at a stamp by
// interpolating between the two neighbours; a static link holds one transform, valid
// at every stamp. Extrapolation is refused: before the oldest sample, after the
// newest, and across a gap wider than max_gap_s. Not thread-safe (TransformBuffer
// guards it).
#include <cstdint>
#include <deque>

#include "core/Expected.h"
#include "tf/LookupFailure.h"
#include "tf/Transform3.h"

namespace tessera {

struct TransformHistoryOptions {
  // How long a dynamic link keeps samples, back from its newest one (the link's own
  // clock, not the wall's: a log replayed from the past keeps its window).
  double history_s = 10.0;
  // Two neighbouring samples further apart than this do not interpolate: a publisher
  // that stalls for this long has not described the motion in between. Five periods
  // of a 10 Hz tf publisher.
  double max_gap_s = 0.5;
  Status validate() const;
};

enum class LinkKind { kDynamic, kStatic };

// The stamps a link takes: those a ROS time (int32 seconds, nanoseconds) can carry,
// which keeps every difference of two stamps, and of a stamp and the window, inside
// int64. Inserts outside are refused; lookups outside fail as too old or in the future.
inline constexpr int64_t kMaxAbsStampNs = (int64_t{1} << 31) * 1000000000;

struct TransformSample {
  int64_t stamp_ns = 0;
  Transform3 T_parent_child;  // checked by MakeTransform3
};

// What an insert did with a sample it took.
enum class InsertOutcome { kAdded, kReplacedSameStamp };

class TransformHistory {
 public:
  TransformHistory(LinkKind kind, TransformHistoryOptions options);

  // Dynamic: keeps samples ordered by stamp whatever order they arrive in; a sample at a
  // stamp already held replaces it (a republished transform is a correction); samples
  // older than history_s behind the newest are dropped, and a sample already that old
  // is refused (kOutOfRange). Static: the sample replaces the one transform, whatever
  // its stamp.
  Expected<InsertOutcome> insert(const TransformSample& sample);

  // T_parent_child at `stamp_ns`. A failure says why in the error and, when `failure`
  // is given, there too.
  Expected<Transform3> lookup(int64_t stamp_ns, LookupFailure* failure = nullptr) const;

  LinkKind kind() const { return kind_; }
  size_t size() const { return samples_.size(); }
  bool empty() const { return samples_.empty(); }
  int64_t oldestStampNs() const { return samples_.front().stamp_ns; }  // not empty
  int64_t newestStampNs() const { return samples_.back().stamp_ns; }   // not empty

 private:
  LinkKind kind_;
  int64_t history_ns_;
  int64_t max_gap_ns_;
  std::deque<TransformSample> samples_;  // by stamp, strictly increasing; one when static
};

}  // namespace tessera
