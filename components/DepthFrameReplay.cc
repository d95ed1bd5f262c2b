#include "components/DepthFrameReplay.h"

#include <chrono>
#include <cmath>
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
  // The camera is the vehicle (handheld / fixed). The sample's stamp is the recording's
  // (the publisher restamps replays with its own clock); one that int64 ns cannot hold is 0.
  const bool stamp_fits = std::isfinite(f.stamp_s) && std::abs(f.stamp_s) < 9e9;
  const DepthFramePose pose{stamp_fits ? std::llround(f.stamp_s * 1e9) : 0, f.stamp_s, *f.T_world_vehicle, Pose2{}};
  auto s = DepthFrameToSample(scanner_, *image, o_.model, pose, &c_);
  if (!s) return bad(f, s.error());
  if (auto st = sink_.publish(std::move(*s)); !st) return bad(f, st.error());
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
