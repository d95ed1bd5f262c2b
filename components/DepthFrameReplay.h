#pragma once
// `tessera depth`'s frame loop: each frame of a DepthSequence becomes one planar scan
// and its Kinect sensor model (components/DepthFramePipeline.h, as every depth source),
// written to the sink; at the recorded rate or fast, once or in a loop. A bad frame
// (unreadable, no pose, no model) is reported on stderr, counted and skipped.
#include <cstdint>
#include <stop_token>
#include <string>

#include "components/DepthFramePipeline.h"
#include "components/DepthScan.h"
#include "components/DepthSequence.h"
#include "components/KinectModel.h"
#include "components/ReplayMode.h"
#include "components/SensorModelSink.h"

namespace tessera {

enum class DepthLooping { kOnce, kLoop };

struct DepthFrameReplayOptions {
  std::string sensor_id;
  ReplayMode replay = ReplayMode::kRecorded;
  int64_t max_frames = 0;  // published frames; 0: no limit
  DepthLooping looping = DepthLooping::kOnce;
  KinectModelOptions model;
};

class DepthFrameReplay {
 public:
  DepthFrameReplay(DepthFrameReplayOptions options, DepthScanner scanner, SensorModelSink& sink)
      : o_(std::move(options)), scanner_(std::move(scanner)), sink_(sink) {}
  // Until the end (once), max_frames, a stop, or a whole pass without a usable frame.
  void run(const DepthSequence& sequence, std::stop_token stop);
  DepthCounters counters() const;

 private:
  // Scans, models and publishes one frame. Returns false for a bad frame.
  bool process(const DepthFrameRef& f, const Expected<DepthImage>& image);
  bool bad(const DepthFrameRef& f, const Error& e);

  DepthFrameReplayOptions o_;
  DepthScanner scanner_;
  SensorModelSink& sink_;
  DepthCounters c_;  // published and write_failures come from the sink
};

}  // namespace tessera
