#include "dds/Ros2ScanSource.h"

#include <algorithm>
#include <cstdio>

#include "Ros2LaserScanPubSubTypes.h"
#include "core/LogEscape.h"
#include "dds/Ros2ScanCodec.h"
#include "dds/SourceStatusPublisher.h"

namespace tessera {

Status Ros2ScanSourceOptions::validate() const {
  if (topic.empty()) return MakeError(ErrorKind::kInvalidArgument, "the LaserScan topic name is empty");
  if (max_scans < 0) return MakeError(ErrorKind::kInvalidArgument, "max_scans must be >= 0");
  return pose.validate();
}

namespace {

struct PendingScan {
  LaserScan scan;
};

msg::SourceStat ToSourceStat(const Ros2ScanCounters& c, const LaserPipeline& pipeline, const Ros2Poser& poser) {
  msg::SourceStat s;
  s.readings_received(c.received);
  s.readings_published(pipeline.published());
  s.readings_rejected(c.rejected + pipeline.counters().scans_rejected);
  s.no_transform(c.pose.no_transform);
  s.tilted(c.pose.tilted);
  s.late(c.pose.late);
  const auto age = poser.newestTransformAgeS();
  s.transform_seen(age.has_value());
  s.newest_transform_age_s(age.value_or(0.0));
  return s;
}

}  // namespace

Expected<Ros2ScanCounters> RunRos2ScanSource(DdsContext& ctx, const Ros2ScanSourceOptions& o, LaserPipeline& pub,
                                             SourceStatusPublisher* status, std::stop_token stop) {
  if (auto s = o.validate(); !s) return s.error();
  const std::string prefix = "laser " + pub.sensorId();
  auto poser = Ros2Poser::Create(ctx, o.pose, prefix);
  if (!poser) return poser.error();
  auto reader = ctx.createReaderOn(TopicKind::kRos2Scan, o.topic,
                                   dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  if (!reader) return reader.error();
  const char* id = pub.sensorId().c_str();
  std::fprintf(stderr, "tessera laser %s: subscribed to ROS 2 LaserScan on %s, poses from %s\n", id, o.topic.c_str(),
               o.pose.source == PoseSource::kFixed
                   ? "fixed options"
                   : (std::string(ToString(o.pose.source)) + " (world frame " + o.pose.lookup.world_frame +
                      ", base frame " + o.pose.lookup.base_frame + ")")
                         .c_str());
  dds::GuardCondition wake;
  const std::stop_callback on_stop(stop, [&wake] { wake.set_trigger_value(true); });
  dds::WaitSet ws;
  (*reader)->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  ws.attach_condition((*reader)->get_statuscondition());
  ws.attach_condition(wake);
  (*poser)->attach(ws);

  Ros2ScanCounters c;
  PoseWaitQueue<PendingScan> waiting(o.pose.wait);
  const auto on_posed = [&](PendingScan p, const SensorPoseResult& r, bool waited) {
    (*poser)->countPosed(waited);
    p.scan.T_world_vehicle = r.T_world_vehicle;
    p.scan.T_vehicle_sensor = r.T_vehicle_sensor;
    pub.publish(p.scan);
  };
  const auto on_failed = [&](PendingScan, const SensorPoseResult& r) { (*poser)->countFailure(r); };
  const auto lookup = [&](const std::string& frame, int64_t stamp_ns) { return (*poser)->lookup(frame, stamp_ns); };
  const auto done = [&] { return o.max_scans > 0 && static_cast<int64_t>(pub.published()) >= o.max_scans; };

  sensor_msgs::msg::dds_::LaserScan_ in;
  while (!stop.stop_requested() && !done()) {
    using Clock = std::chrono::steady_clock;
    WaitForNewsOrDeadline(ws, waiting.nextDeadline());
    // Transforms first: a scan and the transform of its stamp taken in one wake are
    // posed at once, not held.
    (*poser)->drain();
    dds::SampleInfo info;
    for (TakeResult t; (t = TakeNext(*reader, in, info)) != TakeResult::kNone;) {
      ++c.received;
      auto scan = t == TakeResult::kSample
                      ? LaserScanFromRos2(in)
                      : Expected<LaserScan>(MakeError(ErrorKind::kParse, "payload could not be deserialized"));
      if (!scan) {
        ++c.rejected;
        // The error is built from what a remote writer sent: escaped, it stays one line.
        std::fprintf(stderr, "tessera laser %s: LaserScan rejected (%llu so far): %s\n", id,
                     static_cast<unsigned long long>(c.rejected), EscapeForLog(scan.error().ToString()).c_str());
        continue;
      }
      // Validated by LaserScanFromRos2: sec >= 0, nanosec < 1e9.
      scan->stamp_ns = int64_t{in.header().stamp().sec()} * 1000000000 + int64_t{in.header().stamp().nanosec()};
      std::string frame = in.header().frame_id();
      if (!frame.empty() && frame.front() == '/') frame.erase(0, 1);  // as tf2 and dds/Ros2TfCodec do
      const int64_t stamp_ns = scan->stamp_ns;
      waiting.push(PendingScan{std::move(*scan)}, std::move(frame), stamp_ns, Clock::now(), on_failed);
    }
    waiting.drain(Clock::now(), lookup, on_posed, on_failed);
    c.pose = (*poser)->counters();
    if (status) status->publishIfDue(ToSourceStat(c, pub, **poser));
  }
  // Scans still waiting at a stop get their last chance now; the rest are counted, not
  // dropped unseen.
  (*poser)->drain();
  waiting.drain(std::chrono::steady_clock::time_point::max(), lookup, on_posed, on_failed);
  c.pose = (*poser)->counters();
  c.transforms = (*poser)->transformCounters();
  // Asked to stop, or its --max-scans reached (the source as the user wanted it ended).
  if (status) status->publish(ToSourceStat(c, pub, **poser), stop.stop_requested() ? SourceState::kStopped : SourceState::kFinished);
  return c;
}

}  // namespace tessera
