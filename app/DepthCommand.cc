// `tessera depth`: one process per depth camera. Takes depth frames from a TUM RGB-D
// sequence (16-bit PNG + mocap poses), a raw Kinect disparity PGM (NYU Depth V2) or a
// ROS 2 camera driver (sensor_msgs/Image + CameraInfo, posed through the robot's
// transforms), turns each into one planar scan and its Kinect sensor model, and
// publishes it on tessera/sensor_model. The frame loops are library code
// (components/DepthSequence.h, DepthFrameReplay.h; dds/Ros2DepthSource.h,
// SensorModelPublisher.h); this file maps options onto them.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stop_token>

#include "app/CliHelp.h"
#include "app/Commands.h"
#include "app/OptionChecks.h"
#include "app/DdsCli.h"
#include "app/Ros2PoseCli.h"
#include "app/ShutdownSignal.h"
#include "components/DepthFrameReplay.h"
#include "components/DepthSequence.h"
#include "dds/Ros2DepthSource.h"
#include "dds/SensorConnection.h"
#include "dds/SensorModelPublisher.h"
#include "dds/SourceStatusPublisher.h"

namespace tessera {

namespace {

enum class DepthSource { kTum, kNyu, kRos2 };

struct DepthCliOptions {
  DdsOptions dds;
  DepthSource source = DepthSource::kTum;
  std::string path;         // TUM: dataset folder; NYU: the .pgm or its folder
  std::string calibration;  // camera.yaml / kinect_disparity_calibration.yaml; default: in the dataset folder
  std::string sensor_id;
  std::string vehicle;  // empty: none (core/VehicleName.h)
  double rate_hz = 5.0;     // NYU: frame rate of the repeated frame (recorded replay)
  double wait_match_s = 30.0;
  uint32_t wait_match_count = 1;
  double rehandshake_after_s = SensorConnectionOptions{}.rehandshake_after_s;
  int band_rows = 0;        // nearest over the principal row ± band_rows
  DepthScanOptions scan;
  DepthFrameReplayOptions replay;  // replay mode, max frames, looping, Kinect model
  SensorModelCodecOptions codec;
  // ros2
  std::string image_topic = kRos2DepthImageTopic;
  std::string camera_info_topic = kRos2DepthCameraInfoTopic;
  std::string camera_frame;  // empty: each image's header.frame_id
  Ros2PoseCliOptions pose;
  bool pose_options_given = false;   // any of them on the command line (they apply to ros2 only)
  bool file_options_given = false;   // --path, --calibration, --replay, --rate-hz, --loop (tum, nyu only)
  bool ros2_options_given = false;   // --image-topic, --camera-info-topic, --camera-frame (ros2 only)
};

// The tessera/sensor_model writer's options, the same for every depth source but its
// write policy and its stamps' clock.
SensorConnectionOptions ConnectionOptions(const DepthCliOptions& o, WritePolicy policy, ModelStamp stamp) {
  SensorConnectionOptions co;
  SensorModelPublisherOptions& po = co.publisher;
  po.role = "depth";
  po.sensor_id = o.sensor_id;
  po.vehicle = o.vehicle;
  po.reading = "frame";
  po.policy = policy;
  po.stamp = stamp;
  po.wait_match_s = o.wait_match_s;
  po.wait_match_count = o.wait_match_count;
  po.codec = o.codec;
  co.rehandshake_after_s = o.rehandshake_after_s;
  return co;
}

// The ROS 2 camera: frames posed at their header stamps, their models stamped with it.
void RunRos2Depth(const DepthCliOptions& o, const Ros2PoseOptions& pose, ShutdownSignal& shutdown) {
  const char* role = "depth";
  std::stop_source stop;
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.request_stop(); });
  // A live camera: a frame fusion cannot take in time is dropped for the next one.
  const SensorConnectionOptions co = ConnectionOptions(o, WritePolicy::kDropOnTimeout, ModelStamp::kFromReading);
  // The participant and the writer, made again while DDS Security authenticated
  // neither with a fusion process; the readers below go on the participant that stays.
  auto connection = SensorConnection::Create(o.dds, co, stop.get_token());
  if (!connection) Fail(role, connection.error());
  DdsContext& ctx = (*connection)->context();
  SensorModelPublisher& publisher = (*connection)->publisher();
  SourceStatusPublisherOptions so;
  so.sensor_id = o.sensor_id;
  so.source = "ros2";
  so.pose_source = ToString(pose.source);
  auto status = SourceStatusPublisher::Create(ctx, so);
  // Without it (a permissions file older than the topic) the counters reach this log
  // only; the readings still do their work.
  if (!status)
    std::fprintf(stderr, "tessera depth %s: no tessera/source_status writer, the input counters go to this log only: %s\n",
                 o.sensor_id.c_str(), status.error().ToString().c_str());
  Ros2DepthSourceOptions ro;
  ro.sensor_id = o.sensor_id;
  ro.image_topic = o.image_topic;
  ro.camera_info_topic = o.camera_info_topic;
  ro.camera_frame = o.camera_frame;
  ro.pose = pose;
  ro.scan = o.scan;
  ro.model = o.replay.model;
  ro.max_frames = o.replay.max_frames;
  auto c = RunRos2DepthSource(ctx, ro, publisher, status ? status->get() : nullptr, stop.get_token());
  publisher.finish();
  if (!c) Fail(role, c.error());
  std::fprintf(stderr,
               "tessera depth %s: stopping (ROS 2 input: %llu frames received, %llu published, %llu rejected, %llu "
               "without matching camera info, %llu without a transform, %llu tilted, %llu posed late, %llu not "
               "modelled; camera info: %llu received, %llu rejected; write timeouts %llu; beams hit %llu, no return "
               "%llu, no data %llu)\n",
               o.sensor_id.c_str(), static_cast<unsigned long long>(c->received),
               static_cast<unsigned long long>(c->published), static_cast<unsigned long long>(c->rejected),
               static_cast<unsigned long long>(c->no_camera_info), static_cast<unsigned long long>(c->pose.no_transform),
               static_cast<unsigned long long>(c->pose.tilted), static_cast<unsigned long long>(c->pose.late),
               static_cast<unsigned long long>(c->depth.bad_frames),
               static_cast<unsigned long long>(c->camera_info_received),
               static_cast<unsigned long long>(c->camera_info_rejected),
               static_cast<unsigned long long>(c->depth.write_failures),
               static_cast<unsigned long long>(c->depth.beams_hit), static_cast<unsigned long long>(c->depth.beams_no_return),
               static_cast<unsigned long long>(c->depth.beams_no_data));
}

void RunDepth(const DepthCliOptions& opts, ShutdownSignal& shutdown) {
  const char* role = "depth";
  DepthCliOptions o = opts;
  if (const std::string e = SensorIdError(o.sensor_id); !e.empty()) Fail(role, MakeError(ErrorKind::kInvalidArgument, e));
  if (o.band_rows > 0) {
    o.scan.rows = DepthScanOptions::RowSelection::kNearestInBand;
    o.scan.band_half_height_px = o.band_rows;
  }
  if (auto s = o.scan.validate(); !s) Fail(role, s.error());
  if (auto s = o.replay.model.validate(); !s) Fail(role, s.error());
  if (o.source == DepthSource::kRos2) {
    if (o.file_options_given)
      Fail(role, MakeError(ErrorKind::kInvalidArgument,
                           "--path, --calibration, --replay, --rate-hz and --loop apply to --source tum or nyu only"));
    auto pose = ToRos2PoseOptions(o.pose);
    if (!pose) Fail(role, pose.error());
    return RunRos2Depth(o, *pose, shutdown);
  }
  if (o.pose_options_given || o.ros2_options_given)
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "the ROS 2 options (--image-topic, --camera-info-topic, --camera-frame, --pose-source, --pose, "
                         "--mount, --world-frame, ...) apply to --source ros2 only"));
  if (o.path.empty()) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--path is required with --source tum or nyu"));
  auto seq = o.source == DepthSource::kTum ? DepthSequence::OpenTum(o.path, o.calibration, o.rate_hz)
                                           : DepthSequence::OpenNyu(o.path, o.calibration, o.rate_hz);
  if (!seq) Fail(role, seq.error());
  auto scanner = DepthScanner::Create(seq->size.width, seq->size.height, seq->intrinsics, o.scan);
  if (!scanner) Fail(role, scanner.error());
  const BeamGeometry& g = scanner->geometry();
  std::fprintf(stderr,
               "tessera depth %s: %s; %d beams over %.1f deg (max angle error %.2f mrad), rows %d..%d, range %.2f..%.2f "
               "m, model %s, overlap %s, %s\n",
               o.sensor_id.c_str(), seq->description.c_str(), g.beam_count,
               (g.beam_count - 1) * g.angle_increment_rad * 180.0 / M_PI, scanner->maxAngleErrorRad() * 1e3,
               scanner->firstRow(), scanner->lastRow(), o.scan.min_range_m, o.scan.max_range_m,
               ToString(o.replay.model.kind), ToString(o.replay.model.overlap),
               o.replay.replay == ReplayMode::kFast ? "as fast as fusion takes it" : "at the recorded rate");

  std::stop_source stop;
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.request_stop(); });
  // As the laser: a fast replay waits for fusion (every frame gets in), a paced one
  // drops a frame fusion cannot take in time.
  const SensorConnectionOptions co = ConnectionOptions(
      o, o.replay.replay == ReplayMode::kFast ? WritePolicy::kRetryUntilWritten : WritePolicy::kDropOnTimeout,
      ModelStamp::kAtPublication);
  auto connection = SensorConnection::Create(o.dds, co, stop.get_token());
  if (!connection) Fail(role, connection.error());
  SensorModelPublisher& publisher = (*connection)->publisher();
  o.replay.sensor_id = o.sensor_id;
  DepthFrameReplay replay(o.replay, std::move(*scanner), publisher);
  replay.run(*seq, stop.get_token());
  publisher.finish();
  const DepthCounters c = replay.counters();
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
  AddChoiceOption(*cmd, "--source", o->source,
                  Choices<DepthSource>{{"tum", DepthSource::kTum}, {"nyu", DepthSource::kNyu}, {"ros2", DepthSource::kRos2}},
                  "tum (TUM RGB-D folder), nyu (raw Kinect disparity PGM) or ros2 (sensor_msgs/Image + CameraInfo "
                  "from a ROS 2 camera driver)");
  cmd->add_option("--path", o->path,
                  "tum: dataset folder (associations.txt, camera.yaml); nyu: the .pgm or its folder; required for both (default: none)")
      ->check(CLI::ExistingPath);
  cmd->add_option("--calibration", o->calibration,
                  "camera.yaml (tum) or kinect_disparity_calibration.yaml (nyu) (default: the dataset folder's)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sensor-id", o->sensor_id, "unique id of this sensor (DDS key)")->required();
  cmd->add_option("--vehicle", o->vehicle,
                  "the vehicle this sensor rides on, a ROS 2 name token: fusion publishes a map window following "
                  "it on rt/NAME/map and rt/NAME/map_updates (default: none)")
      ->check(VehicleNameCheck());
  AddChoiceOption(*cmd, "--replay", o->replay.replay,
                  Choices<ReplayMode>{{"recorded", ReplayMode::kRecorded}, {"fast", ReplayMode::kFast}},
                  "recorded (tum: frame stamps; nyu: --rate-hz) or fast (paced by fusion)");
  cmd->add_option("--rate-hz", o->rate_hz, "nyu: rate of the repeated frame with --loop (Hz)")->check(FiniteIn(0.1, 60.0));
  cmd->add_option("--image-topic", o->image_topic,
                  "ros2: DDS topic of the depth sensor_msgs/Image (16UC1 mm or 32FC1 m; ROS 2 /camera/depth/image_raw "
                  "is rt/camera/depth/image_raw)");
  cmd->add_option("--camera-info-topic", o->camera_info_topic, "ros2: DDS topic of its sensor_msgs/CameraInfo");
  cmd->add_option("--camera-frame", o->camera_frame,
                  "ros2: the camera's body frame (x forward, z up) to pose the scan in (default: each image's "
                  "header.frame_id, taken as the optical frame (z forward, x right, y down) sensor_msgs/Image names)");
  AddRos2PoseOptions(*cmd, o->pose, "ros2");
  cmd->add_option("--max-frames", o->replay.max_frames, "stop after this many published frames (0: no limit)")
      ->check(FiniteIn(0, 9.2e18));
  cmd->add_flag_function("--loop", [o](std::int64_t) { o->replay.looping = DepthLooping::kLoop; },
                         "start over at the end (tum: the sequence; nyu: the one frame) (default: off)");
  cmd->add_option("--wait-match-s", o->wait_match_s, "wait this long for a fusion process before publishing (s)")
      ->check(FiniteIn(0.0, 86400.0));
  cmd->add_option("--wait-match-count", o->wait_match_count,
                  "wait for this many fusion processes (a sharded fusion: its shard count, so that every shard "
                  "gets the first readings); fewer within --wait-match-s: publish anyway, and say so")
      ->check(FiniteIn(1, 65535));
  cmd->add_option("--rehandshake-after-s", o->rehandshake_after_s,
                  "under DDS Security: when no fusion process matched within this long, make the participant "
                  "again for a fresh authentication handshake, until --wait-match-s is spent (s)")
      ->check(FiniteIn(0.0, 86400.0, IntervalEnds::kOpenLow));
  // Scan extraction.
  cmd->add_option("--band-rows", o->band_rows, "nearest range over the principal row ± this many rows (0: that row)")
      ->check(FiniteIn(0, 240));
  // The ranges are DepthScanOptions' and KinectModelOptions' (validate()), which also
  // check the options against each other (min below max, p_free < prior < p_occ).
  cmd->add_option("--null-band-px", o->scan.null_band_right_px, "columns without data on the right of the image (px)")
      ->check(FiniteIn(0, 16384));  // the largest image side DepthScan reads
  cmd->add_option("--min-range-m", o->scan.min_range_m, "planar ranges below are dropped (m)")
      ->check(FiniteIn(0.0, 1e4, IntervalEnds::kOpenHigh));
  cmd->add_option("--max-range-m", o->scan.max_range_m, "planar ranges at or beyond are no return (m)")
      ->check(FiniteIn(0.0, 1e4, IntervalEnds::kOpen));
  // Sensor model.
  AddChoiceOption(*cmd, "--model", o->replay.model.kind,
                  Choices<KinectModelKind>{{"ideal", KinectModelKind::kIdeal},
                                           {"gaussian", KinectModelKind::kGaussian},
                                           {"half-gaussian", KinectModelKind::kHalfGaussian}},
                  "ideal, gaussian or half-gaussian (paper 002's choice)");
  cmd->add_option("--p-occ", o->replay.model.p_occ, "p(m|z) at the hit")->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--p-free", o->replay.model.p_free, "p(m|z) before the hit")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--prior", o->replay.model.prior, "prior p(m) (paper 002: 0.2 to 0.5)")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--range-cell-m", o->replay.model.range_cell_m, "radial cell size of the model (m)")
      ->check(FiniteIn(0.001, 10.0));
  AddChoiceOption(*cmd, "--no-return", o->replay.model.no_return,
                  Choices<NoReturnPolicy>{{"discard", NoReturnPolicy::kDiscard},
                                          {"no-impact", NoReturnPolicy::kNoImpact}},
                  "discard (unknown) or no-impact (free along the beam)");
  AddChoiceOption(*cmd, "--overlap", o->replay.model.overlap,
                  Choices<OverlapRule>{{"protect-hits", OverlapRule::kProtectHitCells}, {"none", OverlapRule::kNone}},
                  "protect-hits (paper 002's overlapping-cell rule) or none");
  cmd->add_option("--grid-cell-m", o->replay.model.grid_cell_m, "fusion's grid cell size, for the overlapping-cell rule (m)")
      ->check(FiniteIn(0.001, 10.0));
  cmd->callback([o, cmd, &shutdown] {
    o->pose_options_given = AnyRos2PoseOptionGiven(*cmd);
    o->file_options_given = cmd->count("--path") + cmd->count("--calibration") + cmd->count("--replay") +
                                cmd->count("--rate-hz") + cmd->count("--loop") >
                            0;
    o->ros2_options_given =
        cmd->count("--image-topic") + cmd->count("--camera-info-topic") + cmd->count("--camera-frame") > 0;
    RunDepth(*o, shutdown);
  });
}

}  // namespace tessera
