#include "components/DepthFrameReplay.h"

#include <chrono>
#include <cstdio>

namespace tessera {
namespace {

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

bool DepthFrameReplay::process(const DepthFrameRef& f, const Expected<DepthImage>& image) {
  if (!image) return bad(f, image.error());
  if (!f.T_world_vehicle) return bad(f, f.T_world_vehicle.error());
  DepthScanStats ss;
  auto scan = scanner_.scan(*image, &ss);
  if (!scan) return bad(f, scan.error());
  c_.beams_hit += static_cast<uint64_t>(ss.beams_hit);
  c_.beams_no_return += static_cast<uint64_t>(ss.beams_no_return);
  c_.beams_no_data += static_cast<uint64_t>(ss.beams_no_data);
  c_.pixels_no_data += static_cast<uint64_t>(ss.pixels_no_data);
  c_.pixels_below_min += static_cast<uint64_t>(ss.pixels_below_min);
  c_.pixels_beyond_max += static_cast<uint64_t>(ss.pixels_beyond_max);
  scan->stamp_s = f.stamp_s;
  scan->T_world_vehicle = *f.T_world_vehicle;
  scan->T_vehicle_sensor = Pose2{};  // the camera is the vehicle (handheld / fixed)
  KinectModelStats ms;
  auto model = BuildKinectModel(*scan, o_.model, &ms);
  if (!model) return bad(f, model.error());
  c_.cells_protected += static_cast<uint64_t>(ms.cells_protected);
  SensorModelSample s;
  s.T_vehicle_sensor = scan->T_vehicle_sensor;
  s.T_world_vehicle = scan->T_world_vehicle;
  s.model = std::move(*model);
  if (auto st = sink_.publish(std::move(s)); !st) return bad(f, st.error());
  return true;
}

bool DepthFrameReplay::bad(const DepthFrameRef& f, const Error& e) {
  ++c_.bad_frames;
  // File errors already name the file; the others (pose, model) get it here.
  const std::string what = e.ToString();
  if (what.find(f.path) != std::string::npos)
    std::fprintf(stderr, "tessera depth %s: frame dropped: %s\n", o_.sensor_id.c_str(), what.c_str());
  else
    std::fprintf(stderr, "tessera depth %s: frame dropped: %s: %s\n", o_.sensor_id.c_str(), f.path.c_str(),
                 what.c_str());
  return false;
}

void DepthFrameReplay::run(const DepthSequence& seq, std::stop_token stop) {
  auto done = [&] {
    return stop.stop_requested() || (o_.max_frames > 0 && static_cast<int64_t>(sink_.published()) >= o_.max_frames);
  };
  const double t0 = seq.frames.front().stamp_s;
  for (uint64_t lap = 0; !done(); ++lap) {
    const auto wall0 = std::chrono::steady_clock::now();
    uint64_t good = 0;
    for (const DepthFrameRef& f : seq.frames) {
      if (done()) break;
      if (o_.replay == ReplayMode::kRecorded) sink_.sleepUntil(wall0 + Seconds(f.stamp_s - t0));
      if (stop.stop_requested()) break;
      if (process(f, seq.load(f))) ++good;
    }
    if (o_.looping == DepthLooping::kOnce || done()) break;
    if (good == 0) {
      std::fprintf(stderr, "tessera depth %s: no usable frame in a whole pass; stopping\n", o_.sensor_id.c_str());
      break;
    }
    if (o_.replay == ReplayMode::kRecorded)
      sink_.sleepUntil(wall0 + Seconds(seq.frames.back().stamp_s - t0 + seq.lap_gap_s));
  }
}

DepthCounters DepthFrameReplay::counters() const {
  DepthCounters c = c_;
  c.published = sink_.published();
  c.write_failures = sink_.writeFailures();
  return c;
}

}  // namespace tessera
