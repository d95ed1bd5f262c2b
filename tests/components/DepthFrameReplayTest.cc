// DepthFrameReplay (components/DepthFrameReplay.h): bad frames, looping, max_frames.
#include "components/DepthFrameReplay.h"

#include <gtest/gtest.h>

#include "components/FakeSensorModelSink.h"

namespace tessera {
namespace {

constexpr PinholeIntrinsics kTum{517.306408, 516.469215, 318.643040, 255.313989};

DepthSequence ThreeFrames(bool second_has_pose = true) {
  DepthSequence seq;
  seq.frames.push_back(DepthFrameRef{"a.png", 0.0, Pose2{}});
  seq.frames.push_back(DepthFrameRef{"b.png", 0.1,
                                     second_has_pose ? Expected<Pose2>(Pose2{0.1, 0.0, 0.0})
                                                     : Expected<Pose2>(MakeError(ErrorKind::kInconsistent, "no pose"))});
  seq.frames.push_back(DepthFrameRef{"c.png", 0.2, Pose2{0.2, 0.0, 0.0}});
  seq.lap_gap_s = 0.1;
  seq.size = kKinectImageSize;
  seq.intrinsics = kTum;
  seq.load = [](const DepthFrameRef&) -> Expected<DepthImage> {
    DepthImage im;
    im.width = 640;
    im.height = 480;
    im.depth_m.assign(640 * 480, 2.0f);
    return im;
  };
  return seq;
}

DepthScanner Scanner() { return std::move(*DepthScanner::Create(640, 480, kTum, {})); }

TEST(DepthFrameReplay, ABadFrameIsCountedAndSkipped) {
  FakeSensorModelSink sink;
  DepthFrameReplayOptions o;
  o.sensor_id = "d0";
  o.replay = ReplayMode::kFast;
  DepthFrameReplay replay(o, Scanner(), sink);
  std::stop_source stop;
  replay.run(ThreeFrames(false), stop.get_token());
  EXPECT_EQ(sink.samples.size(), 2u);
  EXPECT_EQ(replay.counters().bad_frames, 1u);
  EXPECT_EQ(replay.counters().published, 2u);
  EXPECT_DOUBLE_EQ(sink.samples[1].T_world_vehicle.x_m, 0.2);
  EXPECT_EQ(sink.sleeps, 0);
}

TEST(DepthFrameReplay, LoopsUntilMaxFramesAtTheRecordedRate) {
  FakeSensorModelSink sink;
  DepthFrameReplayOptions o;
  o.sensor_id = "d0";
  o.looping = DepthLooping::kLoop;
  o.max_frames = 7;
  DepthFrameReplay replay(o, Scanner(), sink);
  std::stop_source stop;
  replay.run(ThreeFrames(), stop.get_token());
  EXPECT_EQ(sink.samples.size(), 7u);
  EXPECT_GE(sink.sleeps, 7);  // one per frame, one per lap gap
}

TEST(DepthFrameReplay, StopsAfterAPassWithoutAUsableFrame) {
  FakeSensorModelSink sink;
  DepthFrameReplayOptions o;
  o.sensor_id = "d0";
  o.replay = ReplayMode::kFast;
  o.looping = DepthLooping::kLoop;
  DepthFrameReplay replay(o, Scanner(), sink);
  DepthSequence seq = ThreeFrames();
  seq.load = [](const DepthFrameRef& f) -> Expected<DepthImage> {
    return MakeError(ErrorKind::kIo, f.path + ": cannot open for reading");
  };
  std::stop_source stop;
  replay.run(seq, stop.get_token());
  EXPECT_TRUE(sink.samples.empty());
  EXPECT_EQ(replay.counters().bad_frames, 3u);
}

}  // namespace
}  // namespace tessera
