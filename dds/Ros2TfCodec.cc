#include "dds/Ros2TfCodec.h"

#include <cmath>

#include "core/LogEscape.h"

namespace tessera {

namespace {

Error Bad(ErrorKind kind, const std::string& what, const std::string& message) {
  return MakeError(kind, what + ": " + message);
}

// tf2 drops a leading '/' (ROS 1 names): "/base_link" and "base_link" are one frame.
Expected<std::string> FrameName(const std::string& raw, const char* field, const std::string& what) {
  std::string name = !raw.empty() && raw.front() == '/' ? raw.substr(1) : raw;
  if (name.empty()) return Bad(ErrorKind::kInvalidArgument, what, std::string(field) + " is empty");
  if (name.size() > kMaxRos2FrameIdBytes)
    return Bad(ErrorKind::kOutOfRange, what,
               std::string(field) + " is " + std::to_string(name.size()) + " bytes (at most " +
                   std::to_string(kMaxRos2FrameIdBytes) + ")");
  for (const char c : name)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return Bad(ErrorKind::kInvalidArgument, what, std::string(field) + " holds a control character");
  return name;
}

Expected<int64_t> StampNs(const builtin_interfaces::msg::dds_::Time_& t, const std::string& what) {
  if (t.sec() < 0 || t.nanosec() >= 1000000000u)
    return Bad(ErrorKind::kOutOfRange, what,
               "header stamp " + std::to_string(t.sec()) + " s + " + std::to_string(t.nanosec()) +
                   " ns is not a time (sec >= 0, nanosec < 1e9)");
  return int64_t{t.sec()} * 1000000000 + int64_t{t.nanosec()};
}

Expected<StampedTransform> Make(const std::string& parent_raw, const std::string& child_raw,
                                const builtin_interfaces::msg::dds_::Time_& stamp, const Eigen::Vector3d& t,
                                const geometry_msgs::msg::dds_::Quaternion_& q, const std::string& what) {
  auto parent = FrameName(parent_raw, "header.frame_id", what);
  if (!parent) return parent.error();
  auto child = FrameName(child_raw, "child_frame_id", what);
  if (!child) return child.error();
  if (*parent == *child)
    return Bad(ErrorKind::kInconsistent, what, "frame " + EscapeForLog(*child) + " is given as its own parent");
  auto ns = StampNs(stamp, what);
  if (!ns) return ns.error();
  if (!t.allFinite()) return Bad(ErrorKind::kInvalidArgument, what, "translation is not finite");
  StampedTransform out;
  out.parent_frame = std::move(*parent);
  out.child_frame = std::move(*child);
  out.stamp_ns = *ns;
  // Unchecked here: TransformBuffer::insert judges the rotation (MakeTransform3).
  out.T_parent_child.rotation = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
  out.T_parent_child.translation_m = t;
  return out;
}

}  // namespace

Expected<StampedTransform> TransformFromRos2(const geometry_msgs::msg::dds_::TransformStamped_& in) {
  const auto& v = in.transform().translation();
  return Make(in.header().frame_id(), in.child_frame_id(), in.header().stamp(), Eigen::Vector3d(v.x(), v.y(), v.z()),
              in.transform().rotation(), "TransformStamped");
}

Expected<StampedTransform> TransformFromRos2Odometry(const nav_msgs::msg::dds_::Odometry_& in) {
  const auto& p = in.pose().pose().position();
  return Make(in.header().frame_id(), in.child_frame_id(), in.header().stamp(), Eigen::Vector3d(p.x(), p.y(), p.z()),
              in.pose().pose().orientation(), "Odometry");
}

TfIngestResult IngestTfMessage(const tf2_msgs::msg::dds_::TFMessage_& message, LinkKind kind,
                               TransformBuffer& buffer) {
  TfIngestResult r;
  const auto& all = message.transforms();
  if (all.size() > kMaxTransformsPerTfMessage) {
    r.refused = all.size();
    r.first_error = "TFMessage: " + std::to_string(all.size()) + " transforms (at most " +
                    std::to_string(kMaxTransformsPerTfMessage) + "); the whole message is refused";
    return r;
  }
  for (const auto& in : all) {
    auto t = TransformFromRos2(in);
    Status s = t ? buffer.insert(*t, kind) : Status(t.error());
    if (s) {
      ++r.taken;
      continue;
    }
    ++r.refused;
    if (r.first_error.empty()) r.first_error = s.error().ToString();
  }
  return r;
}

}  // namespace tessera
