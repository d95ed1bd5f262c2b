#pragma once
// The tree of frames a robot publishes (tf2's buffer without ROS): each child frame has
// one parent, each link its TransformHistory. A lookup chains the links from the source
// frame up to the common ancestor and down to the target frame, each evaluated at the
// one stamp asked for, e.g. map -> odom -> base_link -> laser.
//
// Thread-safety: every member function may be called from any thread; one mutex inside
// serialises them (DDS listeners insert while the scan thread looks up; a lookup holds
// it for a few microseconds).
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/Expected.h"
#include "tf/LookupFailure.h"
#include "tf/Transform3.h"
#include "tf/TransformHistory.h"

namespace tessera {

struct TransformBufferOptions {
  TransformHistoryOptions history;  // history_s, max_gap_s of every dynamic link
  // Frames the buffer takes before it refuses transforms naming new ones: frame names
  // come off the network, and each costs a link and its history.
  int max_frames = 1000;
  Status validate() const;
};

// A transform as a TFMessage carries it, not yet checked.
struct StampedTransform {
  std::string parent_frame;
  std::string child_frame;
  int64_t stamp_ns = 0;
  Transform3 T_parent_child;
};

// Counters over the buffer's life. Each refused insert is counted once, under its reason.
struct TransformBufferStats {
  uint64_t inserted = 0;             // samples taken (added or replacing one at the same stamp)
  uint64_t replaced_same_stamp = 0;  // of those, the ones that replaced a sample at their stamp
  uint64_t links_rebuilt = 0;        // a child that changed parent, or static <-> dynamic
  uint64_t refused_invalid = 0;      // NaN, non-unit quaternion, empty frame name, stamp out of range
  uint64_t refused_loop = 0;         // the link would close a loop of frames
  uint64_t refused_too_old = 0;      // older than the link's retention window
  uint64_t refused_frame_limit = 0;  // would add a frame beyond max_frames
};

class TransformBuffer {
 public:
  explicit TransformBuffer(TransformBufferOptions options = {});

  // Takes one transform. The rotation is checked and normalised (MakeTransform3). A
  // child whose parent, or whose kind, differs from its link's is relinked: its old
  // history is dropped and the tree is the new one from then on. A link that would
  // make a frame its own ancestor is refused, and the tree is left as it was.
  Status insert(const StampedTransform& transform, LinkKind kind);

  // T_target_source at `stamp_ns`: maps points in `source_frame` to `target_frame`.
  // The error names the reason (LookupFailure, also written to `failure` when given)
  // and the frames or the link it concerns.
  Expected<Transform3> lookup(const std::string& target_frame, const std::string& source_frame, int64_t stamp_ns,
                              LookupFailure* failure = nullptr) const;

  bool hasFrame(const std::string& frame) const;
  // The frame's parent; none for a root or an unknown frame.
  std::optional<std::string> parentOf(const std::string& frame) const;
  int frameCount() const;
  TransformBufferStats stats() const;

 private:
  struct Link {
    int parent = -1;  // -1: a root
    std::optional<TransformHistory> history;
  };

  int frameIdLocked(const std::string& frame) const;  // -1 when unknown
  int addFrameLocked(const std::string& frame);
  bool isAncestorLocked(int ancestor, int frame) const;
  int rootOfLocked(int frame) const;
  int depthLocked(int frame) const;

  TransformBufferOptions options_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, int> ids_;
  std::vector<std::string> names_;  // by id
  std::vector<Link> links_;         // by child id
  TransformBufferStats stats_;
};

}  // namespace tessera
