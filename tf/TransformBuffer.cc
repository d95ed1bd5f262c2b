#include "tf/TransformBuffer.h"

#include "core/Check.h"

namespace tessera {

namespace {

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

Error LookupError(LookupFailure reason, LookupFailure* failure, ErrorKind kind, const std::string& detail) {
  if (failure) *failure = reason;
  return MakeError(kind, std::string(ToString(reason)) + ": " + detail);
}

}  // namespace

Status TransformBufferOptions::validate() const {
  if (auto s = history.validate(); !s) return s;
  if (!(max_frames >= 2 && max_frames <= 1000000))
    return MakeError(ErrorKind::kInvalidArgument, "max_frames must be in [2, 1000000]");
  return OkStatus();
}

TransformBuffer::TransformBuffer(TransformBufferOptions options) : options_(options) {
  TESSERA_CHECK(options_.validate().ok());
}

int TransformBuffer::frameIdLocked(const std::string& frame) const {
  const auto it = ids_.find(frame);
  return it == ids_.end() ? -1 : it->second;
}

int TransformBuffer::addFrameLocked(const std::string& frame) {
  const int id = static_cast<int>(names_.size());
  ids_.emplace(frame, id);
  names_.push_back(frame);
  links_.emplace_back();
  return id;
}

// The tree has no loop (insert refuses them), so every walk up ends at a root.
bool TransformBuffer::isAncestorLocked(int ancestor, int frame) const {
  for (int f = frame; f != -1; f = links_[f].parent)
    if (f == ancestor) return true;
  return false;
}

int TransformBuffer::rootOfLocked(int frame) const {
  while (links_[frame].parent != -1) frame = links_[frame].parent;
  return frame;
}

int TransformBuffer::depthLocked(int frame) const {
  int depth = 0;
  for (; links_[frame].parent != -1; frame = links_[frame].parent) ++depth;
  return depth;
}

Status TransformBuffer::insert(const StampedTransform& t, LinkKind kind) {
  std::lock_guard lock(mutex_);
  const auto refuse_invalid = [&](const std::string& why) -> Status {
    ++stats_.refused_invalid;
    return MakeError(ErrorKind::kInvalidArgument,
                     "transform " + Quoted(t.parent_frame) + " -> " + Quoted(t.child_frame) + " refused: " + why);
  };
  if (t.parent_frame.empty() || t.child_frame.empty()) return refuse_invalid("empty frame name");
  auto checked = MakeTransform3(t.T_parent_child.rotation, t.T_parent_child.translation_m);
  if (!checked) return refuse_invalid(checked.error().message);
  if (!(t.stamp_ns >= -kMaxAbsStampNs && t.stamp_ns <= kMaxAbsStampNs))
    return refuse_invalid("stamp outside what a ROS time holds");
  if (t.parent_frame == t.child_frame) {
    ++stats_.refused_loop;
    return MakeError(ErrorKind::kInconsistent, "frame loop: " + Quoted(t.child_frame) + " cannot be its own parent");
  }

  int parent = frameIdLocked(t.parent_frame), child = frameIdLocked(t.child_frame);
  const int new_frames = (parent == -1) + (child == -1);
  if (static_cast<int>(names_.size()) + new_frames > options_.max_frames) {
    ++stats_.refused_frame_limit;
    return MakeError(ErrorKind::kOutOfRange, "transform " + Quoted(t.parent_frame) + " -> " + Quoted(t.child_frame) +
                                                 " refused: the buffer holds its limit of " +
                                                 std::to_string(options_.max_frames) + " frames");
  }
  // With both frames known, the new parent must not descend from the child.
  if (parent != -1 && child != -1 && links_[child].parent != parent && isAncestorLocked(child, parent)) {
    ++stats_.refused_loop;
    return MakeError(ErrorKind::kInconsistent, "frame loop: " + Quoted(t.child_frame) + " is an ancestor of " +
                                                   Quoted(t.parent_frame) + ", so it cannot become its child");
  }
  if (parent == -1) parent = addFrameLocked(t.parent_frame);
  if (child == -1) child = addFrameLocked(t.child_frame);

  Link& link = links_[child];
  if (link.history && (link.parent != parent || link.history->kind() != kind)) {
    link.history.reset();
    ++stats_.links_rebuilt;
  }
  if (!link.history) {
    link.parent = parent;
    link.history.emplace(kind, options_.history);
  }
  // A fresh history takes any sample in the stamp range checked above, so a link is
  // never left without one (lookups need a sample on every link).
  auto outcome = link.history->insert({t.stamp_ns, *checked});
  if (!outcome) {
    ++stats_.refused_too_old;
    return MakeError(outcome.error().kind, "transform " + Quoted(t.parent_frame) + " -> " + Quoted(t.child_frame) +
                                               " refused: " + outcome.error().message);
  }
  ++stats_.inserted;
  if (*outcome == InsertOutcome::kReplacedSameStamp && kind == LinkKind::kDynamic) ++stats_.replaced_same_stamp;
  return OkStatus();
}

Expected<Transform3> TransformBuffer::lookup(const std::string& target_frame, const std::string& source_frame,
                                             int64_t stamp_ns, LookupFailure* failure) const {
  std::lock_guard lock(mutex_);
  const int target = frameIdLocked(target_frame), source = frameIdLocked(source_frame);
  for (const auto& [id, name] : {std::pair{target, &target_frame}, std::pair{source, &source_frame}})
    if (id == -1)
      return LookupError(LookupFailure::kUnknownFrame, failure, ErrorKind::kInvalidArgument,
                         "no transform names frame " + Quoted(*name));
  if (rootOfLocked(target) != rootOfLocked(source))
    return LookupError(LookupFailure::kNoPath, failure, ErrorKind::kInconsistent,
                       "from " + Quoted(source_frame) + " (tree of " + Quoted(names_[rootOfLocked(source)]) + ") to " +
                           Quoted(target_frame) + " (tree of " + Quoted(names_[rootOfLocked(target)]) + ")");

  // Walk both frames up to their common ancestor, composing T_ancestor_frame on the way.
  Transform3 T_up_source, T_up_target;
  int s = source, t = target;
  int depth_s = depthLocked(s), depth_t = depthLocked(t);
  const auto step = [&](int& frame, int& depth, Transform3& T_up_frame) -> Status {
    const Link& link = links_[frame];
    auto T_parent_frame = link.history->lookup(stamp_ns, failure);
    if (!T_parent_frame)
      return MakeError(T_parent_frame.error().kind, T_parent_frame.error().message + " (link " +
                                                        Quoted(names_[link.parent]) + " -> " + Quoted(names_[frame]) +
                                                        ", looking up " + Quoted(target_frame) + " <- " +
                                                        Quoted(source_frame) + ")");
    T_up_frame = *T_parent_frame * T_up_frame;
    frame = link.parent;
    --depth;
    return OkStatus();
  };
  while (depth_s > depth_t)
    if (auto st = step(s, depth_s, T_up_source); !st) return st.error();
  while (depth_t > depth_s)
    if (auto st = step(t, depth_t, T_up_target); !st) return st.error();
  while (s != t) {
    if (auto st = step(s, depth_s, T_up_source); !st) return st.error();
    if (auto st = step(t, depth_t, T_up_target); !st) return st.error();
  }
  return T_up_target.inverse() * T_up_source;
}

bool TransformBuffer::hasFrame(const std::string& frame) const {
  std::lock_guard lock(mutex_);
  return frameIdLocked(frame) != -1;
}

std::optional<std::string> TransformBuffer::parentOf(const std::string& frame) const {
  std::lock_guard lock(mutex_);
  const int id = frameIdLocked(frame);
  if (id == -1 || links_[id].parent == -1) return std::nullopt;
  return names_[links_[id].parent];
}

int TransformBuffer::frameCount() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(names_.size());
}

TransformBufferStats TransformBuffer::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace tessera
