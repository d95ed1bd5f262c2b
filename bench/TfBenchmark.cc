#include "bench/TfBenchmark.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "bench/BenchClock.h"
#include "bench/MachineDescription.h"
#include "bench/SampleStatistics.h"
#include "tf/SensorPoseLookup.h"
#include "tf/TransformBuffer.h"

namespace tessera {

namespace {

constexpr int kArity = 4;  // children per frame under base_link
constexpr int kBase = 2;   // map 0, odom 1, base_link 2
constexpr int64_t kS = 1000000000;

int ParentOf(int frame) { return frame <= kBase ? frame - 1 : kBase + (frame - kBase - 1) / kArity; }

std::string FrameName(int frame) {
  if (frame == 0) return "map";
  if (frame == 1) return "odom";
  if (frame == kBase) return "base_link";
  return "frame_" + std::to_string(frame);
}

// A smooth motion per link, turning in all three axes (so that slerp is not the
// identity's shortcut) and moving in all three.
Transform3 MotionAt(int link, double t_s) {
  const double phase = 0.7 * link;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.8 * std::sin(0.5 * t_s + phase), Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.02 * std::sin(1.3 * t_s + phase), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.02 * std::cos(1.1 * t_s + phase), Eigen::Vector3d::UnitX()));
  return {q, {std::cos(0.2 * t_s + phase), std::sin(0.3 * t_s + phase), 0.1 * link}};
}

struct Timed {
  std::vector<double> ns;
  int failed = 0;
  nlohmann::json summary() const {
    return {{"lookups", ns.size()}, {"median_ns", Median(ns)}, {"p99_ns", Percentile(ns, 0.99)}, {"failed", failed}};
  }
};

}  // namespace

Status TfBenchmarkOptions::validate() const {
  if (!(frames >= kBase + 2 && frames <= 100000))
    return MakeError(ErrorKind::kInvalidArgument, "frames must be in [4, 100000]");
  if (!(lookups >= 1 && lookups <= 10000000))
    return MakeError(ErrorKind::kInvalidArgument, "lookups must be in [1, 10000000]");
  if (!(history_s > 0.0 && history_s <= 3600.0))
    return MakeError(ErrorKind::kInvalidArgument, "history_s must be in ]0, 3600] s");
  if (!(publish_hz >= 1.0 && publish_hz <= 1000.0))
    return MakeError(ErrorKind::kInvalidArgument, "publish_hz must be in [1, 1000] Hz");
  return OkStatus();
}

Expected<nlohmann::json> RunTfBenchmark(const TfBenchmarkOptions& o) {
  if (auto s = o.validate(); !s) return s.error();
  TransformBufferOptions bo;
  bo.history.history_s = o.history_s;
  bo.max_frames = o.frames;
  TransformBuffer buffer(bo);

  std::vector<bool> has_children(o.frames, false);
  for (int f = 1; f < o.frames; ++f) has_children[ParentOf(f)] = true;
  std::vector<int> dynamic, leaves;
  for (int f = 1; f < o.frames; ++f) (has_children[f] ? dynamic : leaves).push_back(f);
  int max_depth = 0;
  for (int f = 1; f < o.frames; ++f) {
    int depth = 0;
    for (int g = f; g != 0; g = ParentOf(g)) ++depth;
    max_depth = std::max(max_depth, depth);
  }

  for (const int f : leaves)
    if (auto s = buffer.insert({FrameName(ParentOf(f)), FrameName(f), 0, MotionAt(f, 0.0)}, LinkKind::kStatic); !s)
      return s.error();
  const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / o.publish_hz));
  const int64_t history_ns = static_cast<int64_t>(std::llround(o.history_s * 1e9));
  int samples_per_link = 0;
  for (int64_t t = 0; t <= history_ns; t += period_ns, ++samples_per_link)
    for (const int f : dynamic)
      if (auto s = buffer.insert({FrameName(ParentOf(f)), FrameName(f), t, MotionAt(f, static_cast<double>(t) / kS)},
                                 LinkKind::kDynamic);
          !s)
        return s.error();
  const int64_t newest_ns = static_cast<int64_t>(samples_per_link - 1) * period_ns;

  std::vector<std::string> names;
  for (int f = 0; f < o.frames; ++f) names.push_back(FrameName(f));
  std::mt19937_64 rng(o.seed);
  // Stamps anywhere between the oldest and the newest sample, to the nanosecond.
  const auto random_stamp = [&] { return static_cast<int64_t>(rng() % static_cast<uint64_t>(newest_ns + 1)); };
  const auto random_of = [&](size_t n) { return static_cast<size_t>(rng() % n); };

  double checksum = 0.0;  // keeps the lookups from being optimised away
  Timed per_scan, any_pair, sensor_pose;
  per_scan.ns.reserve(o.lookups);
  any_pair.ns.reserve(o.lookups);
  sensor_pose.ns.reserve(o.lookups);
  // A ROS 2 scan's whole pose (tf/SensorPoseLookup.h): map <- base_link and map <- the
  // sensor, both projected to the plane, the tilt judged.
  SensorPoseLookupOptions pose_options;
  pose_options.world_frame = FrameName(0);
  pose_options.base_frame = FrameName(kBase);
  pose_options.max_tilt_rad = M_PI / 2;  // the bench's mounts are turned every way: time, not refuse
  const auto time_pose = [&](const std::string& sensor, int64_t stamp_ns) {
    const int64_t t0 = BenchMonotonicNs();
    const SensorPoseResult r = LookupSensorPose(buffer, pose_options, sensor, stamp_ns);
    const int64_t t1 = BenchMonotonicNs();
    sensor_pose.ns.push_back(static_cast<double>(t1 - t0));
    if (r.outcome == PoseOutcome::kNoTransform)
      ++sensor_pose.failed;
    else
      checksum += r.T_vehicle_sensor.x_m;
  };
  const auto time_one = [&](Timed& timed, const std::string& target, const std::string& source, int64_t stamp_ns) {
    const int64_t t0 = BenchMonotonicNs();
    auto T = buffer.lookup(target, source, stamp_ns);
    const int64_t t1 = BenchMonotonicNs();
    timed.ns.push_back(static_cast<double>(t1 - t0));
    if (T.ok())
      checksum += T->translation_m.x();
    else
      ++timed.failed;
  };
  for (int i = 0; i < o.lookups; ++i) {
    time_one(per_scan, names[0], names[leaves[random_of(leaves.size())]], random_stamp());
    time_one(any_pair, names[random_of(names.size())], names[random_of(names.size())], random_stamp());
    time_pose(names[leaves[random_of(leaves.size())]], random_stamp());
  }

  nlohmann::json j;
  j["benchmark"] = "tf";
  j["machine"] = MachineDescription();
  j["commit"] = CommitDescription();
  j["frames"] = o.frames;
  j["dynamic_links"] = dynamic.size();
  j["static_links"] = leaves.size();
  j["max_depth_links"] = max_depth;
  j["history_s"] = o.history_s;
  j["publish_hz"] = o.publish_hz;
  j["samples_per_dynamic_link"] = samples_per_link;
  j["seed"] = o.seed;
  j["per_scan_lookup"] = per_scan.summary();
  j["any_pair_lookup"] = any_pair.summary();
  j["per_scan_sensor_pose"] = sensor_pose.summary();
  j["checksum"] = checksum;
  return j;
}

}  // namespace tessera
