#include "dds/Ros2DepthSource.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include "Ros2ImagePubSubTypes.h"
#include "core/LogEscape.h"
#include "dds/Ros2ImageCodec.h"
#include "dds/SourceStatusPublisher.h"

namespace tessera {

Status Ros2DepthSourceOptions::validate() const {
  if (image_topic.empty()) return MakeError(ErrorKind::kInvalidArgument, "the Image topic name is empty");
  if (camera_info_topic.empty()) return MakeError(ErrorKind::kInvalidArgument, "the CameraInfo topic name is empty");
  if (max_frames < 0) return MakeError(ErrorKind::kInvalidArgument, "max_frames must be >= 0");
  if (auto s = scan.validate(); !s) return s;
  if (auto s = model.validate(); !s) return s;
  return pose.validate();
}

namespace {

using Clock = std::chrono::steady_clock;

// An image waiting for its pose, with the calibration it was matched to on arrival.
struct PendingFrame {
  DepthImage image;
  Ros2CameraInfo info;
  int64_t stamp_ns = 0;
};

// One stderr line a second at most for a refusal that repeats at the camera's rate,
// with the running count.
class ThrottledLog {
 public:
  ThrottledLog(std::string prefix, const char* what) : prefix_(std::move(prefix)), what_(what) {}
  void line(uint64_t count, const std::string& reason) {
    const auto now = Clock::now();
    if (now - last_ < std::chrono::seconds(1)) return;
    last_ = now;
    // Built from what a remote writer sent: escaped, it stays one line.
    std::fprintf(stderr, "tessera %s: %s (%llu so far): %s\n", prefix_.c_str(), what_,
                 static_cast<unsigned long long>(count), EscapeForLog(reason).c_str());
  }

 private:
  std::string prefix_;
  const char* what_;
  Clock::time_point last_{};
};

// The scanner of the newest calibration used, rebuilt when the size or the intrinsics
// change (another camera mode, a recalibration).
class ScannerCache {
 public:
  explicit ScannerCache(DepthScanOptions options) : options_(options) {}
  Expected<const DepthScanner*> get(const Ros2CameraInfo& info) {
    const PinholeIntrinsics& k = info.intrinsics;
    if (scanner_ && scanner_->width() == info.width && scanner_->height() == info.height && k.fx_px == k_.fx_px &&
        k.fy_px == k_.fy_px && k.cx_px == k_.cx_px && k.cy_px == k_.cy_px)
      return &*scanner_;
    scanner_.reset();
    auto s = DepthScanner::Create(info.width, info.height, k, options_);
    if (!s) return s.error();
    scanner_ = std::move(*s);
    k_ = k;
    return &*scanner_;
  }

 private:
  DepthScanOptions options_;
  std::optional<DepthScanner> scanner_;
  PinholeIntrinsics k_;
};

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

msg::SourceStat ToSourceStat(const Ros2DepthCounters& c, const Ros2Poser& poser) {
  msg::SourceStat s;
  s.readings_received(c.received);
  s.readings_published(c.published);
  s.readings_rejected(c.rejected + c.depth.bad_frames);
  s.no_transform(c.pose.no_transform);
  s.tilted(c.pose.tilted);
  s.late(c.pose.late);
  s.no_camera_info(c.no_camera_info);
  const auto age = poser.newestTransformAgeS();
  s.transform_seen(age.has_value());
  s.newest_transform_age_s(age.value_or(0.0));
  return s;
}

dds::StatusCondition& DataAvailable(dds::DataReader* reader) {
  reader->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  return reader->get_statuscondition();
}

}  // namespace

Expected<Ros2DepthCounters> RunRos2DepthSource(DdsContext& ctx, const Ros2DepthSourceOptions& o,
                                               SensorModelSink& sink, SourceStatusPublisher* status,
                                               std::stop_token stop) {
  if (auto s = o.validate(); !s) return s.error();
  const std::string prefix = "depth " + o.sensor_id;
  // sensor_msgs/Image names the optical frame; a named camera frame is a body frame.
  Ros2PoseOptions pose = o.pose;
  pose.lookup.sensor_axes = o.camera_frame.empty() ? SensorAxes::kOptical : SensorAxes::kBody;
  auto poser = Ros2Poser::Create(ctx, pose, prefix);
  if (!poser) return poser.error();
  auto images = ctx.createReaderOn(TopicKind::kRos2Image, o.image_topic,
                                   dds::TypeSupport(new sensor_msgs::msg::dds_::Image_PubSubType()));
  if (!images) return images.error();
  auto infos = ctx.createReaderOn(TopicKind::kRos2CameraInfo, o.camera_info_topic,
                                  dds::TypeSupport(new sensor_msgs::msg::dds_::CameraInfo_PubSubType()));
  if (!infos) return infos.error();
  const std::string poses =
      o.pose.source == PoseSource::kFixed
          ? "fixed options"
          : std::string(ToString(o.pose.source)) + " (world frame " + o.pose.lookup.world_frame + ", base frame " +
                o.pose.lookup.base_frame + ", camera frame " +
                (o.camera_frame.empty() ? std::string("each image's") : o.camera_frame) + ")";
  std::fprintf(stderr, "tessera %s: subscribed to ROS 2 Image on %s and CameraInfo on %s, poses from %s\n",
               prefix.c_str(), o.image_topic.c_str(), o.camera_info_topic.c_str(), poses.c_str());

  dds::GuardCondition wake;
  const std::stop_callback on_stop(stop, [&wake] { wake.set_trigger_value(true); });
  dds::WaitSet ws;
  ws.attach_condition(DataAvailable(*images));
  ws.attach_condition(DataAvailable(*infos));
  ws.attach_condition(wake);
  (*poser)->attach(ws);

  Ros2DepthCounters c;
  ThrottledLog rejected_log(prefix, "Image rejected"), info_log(prefix, "CameraInfo rejected"),
      no_info_log(prefix, "frame not published, no matching camera info"),
      bad_frame_log(prefix, "frame not published");
  bool optical_hint_given = false;
  std::map<std::string, Ros2CameraInfo> calibrations;  // the newest per frame id
  ScannerCache scanners(o.scan);
  PoseWaitQueue<PendingFrame> waiting(o.pose.wait);

  const auto done = [&] { return o.max_frames > 0 && static_cast<int64_t>(sink.published()) >= o.max_frames; };
  const auto bad_frame = [&](const Error& e) {
    ++c.depth.bad_frames;
    bad_frame_log.line(c.depth.bad_frames, e.ToString());
  };
  const auto on_posed = [&](PendingFrame f, const SensorPoseResult& r, bool waited) {
    (*poser)->countPosed(waited);
    if (done()) return;  // max_frames reached within this drain
    auto scanner = scanners.get(f.info);
    if (!scanner) return bad_frame(scanner.error());
    const DepthFramePose pose{f.stamp_ns, static_cast<double>(f.stamp_ns) * 1e-9, r.T_world_vehicle,
                              r.T_vehicle_sensor};
    auto sample = DepthFrameToSample(**scanner, f.image, o.model, pose, &c.depth);
    if (!sample) return bad_frame(sample.error());
    if (auto st = sink.publish(std::move(*sample)); !st) bad_frame(st.error());
  };
  const auto on_failed = [&](PendingFrame, const SensorPoseResult& r) {
    (*poser)->countFailure(r);
    // A driver that names a body frame in its images (against sensor_msgs/Image's
    // convention) leans a right angle once turned as optical: say what to do, once.
    if (r.outcome == PoseOutcome::kTilted && o.camera_frame.empty() && !optical_hint_given &&
        std::abs(r.tilt_rad - M_PI / 2) < 0.2) {
      optical_hint_given = true;
      std::fprintf(stderr,
                   "tessera %s: the images' frame, taken as an optical frame (z forward, y down), leans about 90 "
                   "degrees: if the driver names a body frame (x forward, z up) in its images, pass it with "
                   "--camera-frame\n",
                   prefix.c_str());
    }
  };
  const auto lookup = [&](const std::string& frame, int64_t stamp_ns) { return (*poser)->lookup(frame, stamp_ns); };

  sensor_msgs::msg::dds_::Image_ image_in;
  sensor_msgs::msg::dds_::CameraInfo_ info_in;
  while (!stop.stop_requested() && !done()) {
    WaitForNewsOrDeadline(ws, waiting.nextDeadline());
    // Transforms and calibrations first: an image and the transform or calibration it
    // needs, taken in one wake, are used at once.
    (*poser)->drain();
    dds::SampleInfo info;
    for (TakeResult t; (t = TakeNext(*infos, info_in, info)) != TakeResult::kNone;) {
      ++c.camera_info_received;
      auto cal = t == TakeResult::kSample ? CameraInfoFromRos2(info_in)
                                          : Expected<Ros2CameraInfo>(MakeError(
                                                ErrorKind::kParse, "CameraInfo: payload could not be deserialized"));
      if (cal && !calibrations.count(cal->frame_id) && calibrations.size() >= kRos2DepthMaxCameraFrames)
        cal = MakeError(ErrorKind::kOutOfRange, "CameraInfo: frame " + cal->frame_id + " would be camera frame " +
                                                    std::to_string(kRos2DepthMaxCameraFrames + 1) + " (at most " +
                                                    std::to_string(kRos2DepthMaxCameraFrames) + ")");
      if (!cal) {
        ++c.camera_info_rejected;
        info_log.line(c.camera_info_rejected, cal.error().ToString());
        continue;
      }
      std::string frame = cal->frame_id;
      calibrations.insert_or_assign(std::move(frame), std::move(*cal));
    }
    for (TakeResult t; (t = TakeNext(*images, image_in, info)) != TakeResult::kNone;) {
      ++c.received;
      auto frame = t == TakeResult::kSample
                       ? DepthImageFromRos2(image_in)
                       : Expected<Ros2DepthImage>(MakeError(ErrorKind::kParse, "Image: payload could not be deserialized"));
      if (!frame) {
        ++c.rejected;
        rejected_log.line(c.rejected, frame.error().ToString());
        continue;
      }
      // The calibration of this frame and size, never another's: intrinsics of another
      // resolution would put every beam at a wrong angle.
      const auto cal = calibrations.find(frame->frame_id);
      if (cal == calibrations.end() || !CameraInfoMatches(cal->second, frame->image)) {
        ++c.no_camera_info;
        no_info_log.line(c.no_camera_info,
                         cal == calibrations.end()
                             ? "no CameraInfo on " + o.camera_info_topic + " for frame \"" + frame->frame_id + "\""
                             : "the CameraInfo of frame \"" + frame->frame_id + "\" is " +
                                   SizeText(cal->second.width, cal->second.height) + ", the image " +
                                   SizeText(frame->image.width, frame->image.height));
        continue;
      }
      std::string sensor_frame = o.camera_frame.empty() ? frame->frame_id : o.camera_frame;
      const int64_t stamp_ns = frame->stamp_ns;
      waiting.push(PendingFrame{std::move(frame->image), cal->second, stamp_ns}, std::move(sensor_frame), stamp_ns,
                   Clock::now(), on_failed);
    }
    waiting.drain(Clock::now(), lookup, on_posed, on_failed);
    c.pose = (*poser)->counters();
    c.published = sink.published();
    if (status) status->publishIfDue(ToSourceStat(c, **poser));
  }
  // Frames still waiting at a stop get their last chance now; the rest are counted, not
  // dropped unseen.
  (*poser)->drain();
  waiting.drain(Clock::time_point::max(), lookup, on_posed, on_failed);
  c.pose = (*poser)->counters();
  c.published = sink.published();
  c.depth.published = c.published;
  c.depth.write_failures = sink.writeFailures();
  // Asked to stop, or its --max-frames reached (the source as the user wanted it ended).
  if (status) status->publish(ToSourceStat(c, **poser), stop.stop_requested() ? SourceState::kStopped : SourceState::kFinished);
  return c;
}

}  // namespace tessera
