// `tessera depth`: one process per depth camera. Takes depth frames from a TUM RGB-D
// sequence (16-bit PNG + mocap poses) or a raw Kinect disparity PGM (NYU Depth V2),
// turns each into one planar scan (components/DepthScan.h) and its Kinect sensor
// model (components/KinectModel.h), and publishes it on tessera/sensor_model.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <thread>

#include "SensorModelPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/SensorPacing.h"
#include "app/ShutdownSignal.h"
#include "components/DepthImageIo.h"
#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorModelCodec.h"

namespace tessera {

namespace {

namespace fs = std::filesystem;

enum class DepthSource { kTum, kNyu };
enum class DepthReplay { kFast, kRecorded };
enum class Looping { kOnce, kLoop };

struct DepthCliOptions {
  DdsOptions dds;
  DepthSource source = DepthSource::kTum;
  std::string path;         // TUM: dataset folder; NYU: the .pgm or its folder
  std::string calibration;  // camera.yaml / kinect_disparity_calibration.yaml; default: in the dataset folder
  std::string sensor_id;
  DepthReplay replay = DepthReplay::kRecorded;
  double rate_hz = 5.0;     // NYU: frame rate of the repeated frame (recorded replay)
  int64_t max_frames = 0;   // published frames; 0: no limit
  Looping looping = Looping::kOnce;
  double wait_match_s = 30.0;
  int band_rows = 0;        // nearest over the principal row ± band_rows
  DepthScanOptions scan;
  KinectModelOptions model;
  SensorModelCodecOptions codec;
};

// One frame to load: a file, its time in the sequence and its pose (or why it has none).
struct FrameRef {
  std::string path;
  double stamp_s = 0.0;
  Expected<Pose2> T_world_vehicle = Pose2{};
};

struct DepthCounters {
  uint64_t published = 0, bad_frames = 0, write_failures = 0;
  uint64_t beams_hit = 0, beams_no_return = 0, beams_no_data = 0;
  uint64_t pixels_no_data = 0, pixels_below_min = 0, pixels_beyond_max = 0, cells_protected = 0;
};

// As the laser: a fast replay waits for fusion (every frame gets in), a paced one
// drops a frame fusion cannot take in time.
enum class WritePolicy { kDropOnTimeout, kRetryUntilWritten };

class DepthPipeline {
 public:
  DepthPipeline(const DepthCliOptions& o, DepthScanner scanner, dds::DataWriter* w, const ShutdownSignal& shutdown,
                WritePolicy policy)
      : o_(o), scanner_(std::move(scanner)), writer_(w), shutdown_(shutdown), policy_(policy) {}

  // Loads, scans, models, encodes and writes one frame. Returns false for a bad
  // frame (reported, counted, dropped).
  bool process(const FrameRef& f, const Expected<DepthImage>& image) {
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
    s.sensor_id = o_.sensor_id;
    s.sequence = ++sequence_;
    s.stamp_ns = NowNs();
    s.T_vehicle_sensor = scan->T_vehicle_sensor;
    s.T_world_vehicle = scan->T_world_vehicle;
    s.model = std::move(*model);
    if (auto st = EncodeSensorModel(s, o_.codec, msg_); !st) return bad(f, st.error());
    while (!writer_->write(&msg_)) {
      ++c_.write_failures;
      if (policy_ == WritePolicy::kDropOnTimeout || shutdown_.requested()) return true;
    }
    ++c_.published;
    return true;
  }
  const DepthCounters& counters() const { return c_; }
  const DepthScanner& scanner() const { return scanner_; }

 private:
  bool bad(const FrameRef& f, const Error& e) {
    ++c_.bad_frames;
    // File errors already name the file; the others (pose, model) get it here.
    const std::string what = e.ToString();
    if (what.find(f.path) != std::string::npos)
      std::fprintf(stderr, "tessera depth %s: frame dropped: %s\n", o_.sensor_id.c_str(), what.c_str());
    else
      std::fprintf(stderr, "tessera depth %s: frame dropped: %s: %s\n", o_.sensor_id.c_str(), f.path.c_str(), what.c_str());
    return false;
  }
  const DepthCliOptions& o_;
  DepthScanner scanner_;
  dds::DataWriter* writer_;
  const ShutdownSignal& shutdown_;
  WritePolicy policy_;
  msg::SensorModel msg_;
  uint64_t sequence_ = 0;
  DepthCounters c_;
};

// What a source gives the frame loop: the frames of one pass, the gap after the
// last before a pass repeats, how to load one, the camera.
struct SourcePlan {
  std::vector<FrameRef> frames;
  double lap_gap_s = 0.0;
  std::function<Expected<DepthImage>(const FrameRef&)> load;
  ImageSize size;
  PinholeIntrinsics intrinsics;
  std::string description;
};

SourcePlan PlanTum(const DepthCliOptions& o) {
  const char* role = "depth";
  const fs::path dir(o.path);
  if (!fs::is_directory(dir))
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--source tum needs --path DIR (the dataset folder), got " + o.path));
  auto cam = ReadTumCameraYaml(o.calibration.empty() ? (dir / "camera.yaml").string() : o.calibration);
  if (!cam) Fail(role, cam.error());
  auto assoc = ReadTumAssociations((dir / "associations.txt").string());
  if (!assoc) Fail(role, assoc.error());
  if (assoc->empty()) Fail(role, MakeError(ErrorKind::kInconsistent, (dir / "associations.txt").string() + ": no frames"));
  SourcePlan p;
  for (const TumFrame& f : *assoc)
    p.frames.push_back(FrameRef{(dir / f.depth_file).string(), f.depth_stamp_s, TumGroundPose(f)});
  const double span = p.frames.back().stamp_s - p.frames.front().stamp_s;
  p.lap_gap_s = p.frames.size() > 1 ? span / static_cast<double>(p.frames.size() - 1) : 1.0 / o.rate_hz;
  const double scale = cam->depth_scale;
  const ImageSize size = cam->size;
  p.load = [scale, size](const FrameRef& f) { return ReadTumDepthPng(f.path, scale, size); };
  p.size = cam->size;
  p.intrinsics = cam->intrinsics;
  p.description = "TUM RGB-D " + o.path + " (" + std::to_string(p.frames.size()) + " frames)";
  return p;
}

SourcePlan PlanNyu(const DepthCliOptions& o) {
  const char* role = "depth";
  fs::path pgm(o.path);
  if (fs::is_directory(pgm)) pgm /= "NYU_depth.pgm";
  const fs::path cal_path =
      o.calibration.empty() ? pgm.parent_path() / "kinect_disparity_calibration.yaml" : fs::path(o.calibration);
  auto cal = ReadKinectCalibrationYaml(cal_path.string());
  if (!cal) Fail(role, cal.error());
  SourcePlan p;
  p.frames.push_back(FrameRef{pgm.string(), 0.0, Pose2{}});  // a fixed camera at the world origin
  p.lap_gap_s = 1.0 / o.rate_hz;
  const KinectDisparityCalibration disparity = cal->disparity;
  p.load = [disparity](const FrameRef& f) { return ReadKinectRawDisparityPgm(f.path, disparity); };
  p.size = kKinectImageSize;
  p.intrinsics = cal->depth_intrinsics;
  p.description = "raw Kinect disparity " + pgm.string();
  return p;
}

void RunDepth(const DepthCliOptions& opts, ShutdownSignal& shutdown) {
  const char* role = "depth";
  DepthCliOptions o = opts;
  if (o.sensor_id.empty() || o.sensor_id.size() > 64)
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--sensor-id must have 1..64 characters"));
  if (o.band_rows > 0) {
    o.scan.rows = DepthScanOptions::RowSelection::kNearestInBand;
    o.scan.band_half_height_px = o.band_rows;
  }
  if (auto s = o.scan.validate(); !s) Fail(role, s.error());
  if (auto s = o.model.validate(); !s) Fail(role, s.error());
  SourcePlan plan = o.source == DepthSource::kTum ? PlanTum(o) : PlanNyu(o);
  auto scanner = DepthScanner::Create(plan.size.width, plan.size.height, plan.intrinsics, o.scan);
  if (!scanner) Fail(role, scanner.error());
  const BeamGeometry& g = scanner->geometry();
  std::fprintf(stderr,
               "tessera depth %s: %s; %d beams over %.1f deg (max angle error %.2f mrad), rows %d..%d, range %.2f..%.2f "
               "m, model %s, overlap %s, %s\n",
               o.sensor_id.c_str(), plan.description.c_str(), g.beam_count,
               (g.beam_count - 1) * g.angle_increment_rad * 180.0 / M_PI, scanner->maxAngleErrorRad() * 1e3,
               scanner->firstRow(), scanner->lastRow(), o.scan.min_range_m, o.scan.max_range_m, ToString(o.model.kind),
               ToString(o.model.overlap),
               o.replay == DepthReplay::kFast ? "as fast as fusion takes it" : "at the recorded rate");

  auto ctx = DdsContext::Create(o.dds);
  if (!ctx) Fail(role, ctx.error());
  auto writer = (*ctx)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
  if (!writer) Fail(role, writer.error());
  if (!WaitForMatch(*writer, 1, o.wait_match_s))
    std::fprintf(stderr, "tessera depth %s: no fusion process matched within %.0f s; publishing anyway\n",
                 o.sensor_id.c_str(), o.wait_match_s);
  DepthPipeline pipe(o, std::move(*scanner), *writer, shutdown,
                     o.replay == DepthReplay::kFast ? WritePolicy::kRetryUntilWritten : WritePolicy::kDropOnTimeout);

  auto done = [&] {
    return shutdown.requested() || (o.max_frames > 0 && static_cast<int64_t>(pipe.counters().published) >= o.max_frames);
  };
  const double t0 = plan.frames.front().stamp_s;
  for (uint64_t lap = 0; !done(); ++lap) {
    const auto wall0 = std::chrono::steady_clock::now();
    uint64_t good = 0;
    for (const FrameRef& f : plan.frames) {
      if (done()) break;
      if (o.replay == DepthReplay::kRecorded)
        SleepUntilOrShutdown(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                         std::chrono::duration<double>(f.stamp_s - t0)),
                             shutdown, **writer);
      if (shutdown.requested()) break;
      if (pipe.process(f, plan.load(f))) ++good;
    }
    if (o.looping == Looping::kOnce || done()) break;
    if (good == 0) {
      std::fprintf(stderr, "tessera depth %s: no usable frame in a whole pass; stopping\n", o.sensor_id.c_str());
      break;
    }
    if (o.replay == DepthReplay::kRecorded)
      SleepUntilOrShutdown(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(plan.frames.back().stamp_s - t0 + plan.lap_gap_s)),
                           shutdown, **writer);
  }
  // Let reliable delivery finish before the participant goes away (bounded: fusion may be gone).
  (*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(shutdown.requested() ? 1 : 5, 0));
  const DepthCounters& c = pipe.counters();
  std::fprintf(stderr,
               "tessera depth %s: stopping (published %llu, bad frames %llu, write timeouts %llu; beams hit %llu, "
               "no return %llu, no data %llu; pixels dropped: no data %llu, below min %llu, beyond max %llu; "
               "cells protected %llu)\n",
               o.sensor_id.c_str(), static_cast<unsigned long long>(c.published),
               static_cast<unsigned long long>(c.bad_frames), static_cast<unsigned long long>(c.write_failures),
               static_cast<unsigned long long>(c.beams_hit), static_cast<unsigned long long>(c.beams_no_return),
               static_cast<unsigned long long>(c.beams_no_data), static_cast<unsigned long long>(c.pixels_no_data),
               static_cast<unsigned long long>(c.pixels_below_min), static_cast<unsigned long long>(c.pixels_beyond_max),
               static_cast<unsigned long long>(c.cells_protected));
}

}  // namespace

void AddDepthCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<DepthCliOptions>();
  CLI::App* cmd = app.add_subcommand("depth", "One depth camera: depth frames in, Kinect sensor models out on DDS");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--source", o->source, "tum (TUM RGB-D folder) or nyu (raw Kinect disparity PGM)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, DepthSource>{{"tum", DepthSource::kTum}, {"nyu", DepthSource::kNyu}}));
  cmd->add_option("--path", o->path, "tum: dataset folder (associations.txt, camera.yaml); nyu: the .pgm or its folder")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("--calibration", o->calibration,
                  "camera.yaml (tum) or kinect_disparity_calibration.yaml (nyu); default: the dataset folder's")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sensor-id", o->sensor_id, "unique id of this sensor (DDS key)")->required();
  cmd->add_option("--replay", o->replay, "recorded (tum: frame stamps; nyu: --rate-hz) or fast (paced by fusion)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, DepthReplay>{{"fast", DepthReplay::kFast}, {"recorded", DepthReplay::kRecorded}}));
  cmd->add_option("--rate-hz", o->rate_hz, "nyu: rate of the repeated frame with --loop (Hz)")->check(CLI::Range(0.1, 60.0));
  cmd->add_option("--max-frames", o->max_frames, "stop after this many published frames (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag_function("--loop", [o](std::int64_t) { o->looping = Looping::kLoop; },
                         "start over at the end (tum: the sequence; nyu: the one frame)");
  cmd->add_option("--wait-match-s", o->wait_match_s, "wait this long for a fusion process before publishing");
  // Scan extraction.
  cmd->add_option("--band-rows", o->band_rows, "nearest range over the principal row ± this many rows (0: that row)")
      ->check(CLI::Range(0, 240));
  cmd->add_option("--null-band-px", o->scan.null_band_right_px, "columns without data on the right of the image");
  cmd->add_option("--min-range-m", o->scan.min_range_m, "planar ranges below are dropped (m)");
  cmd->add_option("--max-range-m", o->scan.max_range_m, "planar ranges at or beyond are no return (m)");
  // Sensor model.
  cmd->add_option("--model", o->model.kind, "ideal, gaussian or half-gaussian (paper 002's choice)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, KinectModelKind>{
          {"ideal", KinectModelKind::kIdeal}, {"gaussian", KinectModelKind::kGaussian},
          {"half-gaussian", KinectModelKind::kHalfGaussian}}));
  cmd->add_option("--p-occ", o->model.p_occ, "p(m|z) at the hit");
  cmd->add_option("--p-free", o->model.p_free, "p(m|z) before the hit");
  cmd->add_option("--prior", o->model.prior, "prior p(m) (paper 002: 0.2 to 0.5)");
  cmd->add_option("--range-cell-m", o->model.range_cell_m, "radial cell size of the model (m)");
  cmd->add_option("--no-return", o->model.no_return, "discard (unknown) or no-impact (free along the beam)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, NoReturnPolicy>{
          {"discard", NoReturnPolicy::kDiscard}, {"no-impact", NoReturnPolicy::kNoImpact}}));
  cmd->add_option("--overlap", o->model.overlap, "protect-hits (paper 002's overlapping-cell rule) or none")
      ->transform(CLI::CheckedTransformer(std::map<std::string, OverlapRule>{
          {"none", OverlapRule::kNone}, {"protect-hits", OverlapRule::kProtectHitCells}}));
  cmd->add_option("--grid-cell-m", o->model.grid_cell_m, "fusion's grid cell size, for the overlapping-cell rule (m)");
  cmd->callback([o, &shutdown] { RunDepth(*o, shutdown); });
}

}  // namespace tessera
