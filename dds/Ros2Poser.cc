#include "dds/Ros2Poser.h"

#include <algorithm>
#include <cstdio>

#include "core/LogEscape.h"

namespace tessera {

const char* ToString(PoseSource source) {
  switch (source) {
    case PoseSource::kTf: return "tf";
    case PoseSource::kOdometry: return "odom";
    case PoseSource::kFixed: return "fixed";
  }
  return "?";
}

void WaitForNewsOrDeadline(dds::WaitSet& waitset, std::optional<std::chrono::steady_clock::time_point> deadline) {
  auto timeout = std::chrono::nanoseconds(std::chrono::seconds(1));
  if (deadline)
    timeout = std::clamp<std::chrono::nanoseconds>(*deadline - std::chrono::steady_clock::now(),
                                                   std::chrono::nanoseconds(0), timeout);
  dds::ConditionSeq active;
  waitset.wait(active, eprosima::fastrtps::Duration_t(static_cast<int32_t>(timeout.count() / 1000000000),
                                                      static_cast<uint32_t>(timeout.count() % 1000000000)));
}

Status Ros2PoseOptions::validate() const {
  if (auto s = lookup.validate(); !s) return s;
  if (auto s = wait.validate(); !s) return s;
  if (auto s = buffer.validate(); !s) return s;
  if (source == PoseSource::kFixed && !fixed_T_world_vehicle.isFinite())
    return MakeError(ErrorKind::kInvalidArgument, "the fixed vehicle pose must be finite");
  if (source != PoseSource::kFixed) {
    for (const std::string* t : {&tf_static_topic, source == PoseSource::kTf ? &tf_topic : &odometry_topic})
      if (t->empty()) return MakeError(ErrorKind::kInvalidArgument, "a transform topic name is empty");
  }
  // The wait is how long a reading is held, the history how far back a lookup reaches:
  // a reading held beyond the history could only end "too old".
  if (wait.wait_s > buffer.history.history_s)
    return MakeError(ErrorKind::kInvalidArgument, "the transform wait must not exceed the transform history");
  return OkStatus();
}

Ros2Poser::Ros2Poser(Ros2PoseOptions options, std::string log_prefix)
    : o_(std::move(options)), log_prefix_(std::move(log_prefix)), buffer_(o_.buffer) {}

Expected<std::unique_ptr<Ros2Poser>> Ros2Poser::Create(DdsContext& ctx, const Ros2PoseOptions& o,
                                                       std::string log_prefix) {
  if (auto s = o.validate(); !s) return s.error();
  std::unique_ptr<Ros2Poser> p(new Ros2Poser(o, std::move(log_prefix)));
  if (o.source == PoseSource::kFixed) return p;
  Ros2TransformListenerOptions lo;
  lo.topics = o.source == PoseSource::kTf ? TransformTopics::kTf : TransformTopics::kOdometry;
  lo.tf_topic = o.tf_topic;
  lo.tf_static_topic = o.tf_static_topic;
  lo.odometry_topic = o.odometry_topic;
  lo.log_prefix = p->log_prefix_;
  auto l = Ros2TransformListener::Create(ctx, lo, p->buffer_);
  if (!l) return l.error();
  p->listener_ = std::move(*l);
  return p;
}

void Ros2Poser::attach(dds::WaitSet& waitset) {
  if (listener_) listener_->attach(waitset);
}

void Ros2Poser::drain() {
  if (listener_) listener_->drain();
}

SensorPoseResult Ros2Poser::lookup(const std::string& sensor_frame, int64_t stamp_ns) const {
  if (o_.source == PoseSource::kFixed) {
    SensorPoseResult r;
    r.outcome = PoseOutcome::kPosed;
    r.T_world_vehicle = o_.fixed_T_world_vehicle;
    r.T_vehicle_sensor = o_.lookup.T_vehicle_sensor;
    return r;
  }
  return LookupSensorPose(buffer_, o_.lookup, sensor_frame, stamp_ns);
}

void Ros2Poser::countFailure(const SensorPoseResult& r) {
  const bool tilted = r.outcome == PoseOutcome::kTilted;
  uint64_t& count = tilted ? c_.tilted : c_.no_transform;
  ++count;
  // One line a second per outcome: a missing link fails every scan, at the scan rate.
  auto& last = tilted ? last_tilted_line_ : last_no_transform_line_;
  const auto now = std::chrono::steady_clock::now();
  if (now - last < std::chrono::seconds(1)) return;
  last = now;
  std::string hint;
  if (!tilted && r.failure == LookupFailure::kUnknownFrame && !buffer_.hasFrame(o_.lookup.world_frame))
    hint = buffer_.frameCount() == 0
               ? " (no transform has arrived yet: is the robot publishing on the same domain?)"
               : " (the world frame is not in the tree: a robot without localisation has no map frame; "
                 "try --world-frame odom)";
  std::fprintf(stderr, "tessera %s: reading not published, %s (%llu so far): %s%s\n", log_prefix_.c_str(),
               tilted ? "tilted" : "no transform", static_cast<unsigned long long>(count),
               EscapeForLog(r.message).c_str(), hint.c_str());
}

Ros2TransformListenerCounters Ros2Poser::transformCounters() const {
  return listener_ ? listener_->counters() : Ros2TransformListenerCounters{};
}

std::optional<double> Ros2Poser::newestTransformAgeS() const {
  if (!listener_ || !listener_->newestTakenAt()) return std::nullopt;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - *listener_->newestTakenAt()).count();
}

}  // namespace tessera
