// `tessera laser`: one process per laser. Takes scans from the simulator, a CARMEN
// log or a ROS 2 topic, turns each into its inverse sensor model and publishes it on
// tessera/sensor_model. The sources and the pipeline are library code
// (components/SimLaserSource.h, CarmenLogReplay.h, LaserPipeline.h;
// dds/Ros2ScanSource.h, SensorModelPublisher.h); this file maps options onto them.
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <stop_token>

#include "app/CliHelp.h"
#include "app/Commands.h"
#include "app/OptionChecks.h"
#include "app/DdsCli.h"
#include "app/Ros2PoseCli.h"
#include "app/ShutdownSignal.h"
#include "components/CarmenLogReplay.h"
#include "components/GzipLineStream.h"
#include "components/LaserPipeline.h"
#include "components/SimLaserSource.h"
#include "dds/Ros2ScanSource.h"
#include "dds/SensorConnection.h"
#include "dds/SensorModelPublisher.h"
#include "dds/SourceStatusPublisher.h"

namespace tessera {

namespace {

enum class SourceKind { kSim, kLog, kRos2 };

struct LaserCliOptions {
  DdsOptions dds;
  SourceKind source = SourceKind::kSim;
  std::string sensor_id;
  std::string vehicle;  // empty: none (core/VehicleName.h)
  SimLaserSourceOptions sim;
  CarmenLogReplayOptions log;
  std::string ros_topic = kRos2ScanTopic;
  Ros2PoseCliOptions pose;  // ros2: where each scan's pose comes from
  bool pose_options_given = false;  // any of them on the command line (they apply to ros2 only)
  int64_t max_scans = 0;  // 0: no limit
  // log: readings at or above this are no return (NoReturnRule::kAtOrAbove); unset:
  // the known codes and the log's detected one (components/CarmenNoReturnSentinel.h).
  std::optional<double> no_return_at_or_above_m;
  double wait_match_s = 30.0;
  uint32_t wait_match_count = 1;
  double rehandshake_after_s = SensorConnectionOptions{}.rehandshake_after_s;
  LaserModelOptions model;
  SensorModelCodecOptions codec;
};

// A cap beyond any replay's rate: a larger one would be no cap, said differently.
constexpr double kMaxReplayHz = 1e6;

void Validate(const LaserCliOptions& o) {
  const char* role = "laser";
  if (const std::string e = SensorIdError(o.sensor_id); !e.empty()) Fail(role, MakeError(ErrorKind::kInvalidArgument, e));
  if (auto s = o.model.model.validate(); !s) Fail(role, s.error());
  if (o.source == SourceKind::kLog && o.log.log_path.empty())
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--source log needs --log PATH"));
  // Before DDS and the wait for fusion: a log that cannot be read (not a regular file,
  // a broken gzip header) is refused at once.
  if (o.source == SourceKind::kLog) {
    auto probe = GzipLineStream::Open(o.log.log_path, "CARMEN log", static_cast<size_t>(o.log.reader.max_line_bytes));
    if (!probe) Fail(role, probe.error());
  }
  if (o.pose_options_given && o.source != SourceKind::kRos2)
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "the pose options (--pose-source, --pose, --mount, --world-frame, ...) apply to --source ros2 "
                         "only"));
  if (o.source == SourceKind::kRos2)
    if (auto p = ToRos2PoseOptions(o.pose); !p) Fail(role, p.error());
  if (o.log.skip_scans < 0) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--skip-scans must be >= 0"));
  if (o.log.skip_scans > 0 && o.source != SourceKind::kLog)
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--skip-scans applies to --source log only"));
  if (o.no_return_at_or_above_m) {
    if (!std::isfinite(*o.no_return_at_or_above_m) || !(*o.no_return_at_or_above_m > 0.0))
      Fail(role, MakeError(ErrorKind::kInvalidArgument, "--no-return-at-or-above-m must be a finite number > 0 (m)"));
    if (o.source != SourceKind::kLog)
      Fail(role, MakeError(ErrorKind::kInvalidArgument, "--no-return-at-or-above-m applies to --source log only"));
    CarmenReaderOptions ro = o.log.reader;
    ro.no_return_rule = NoReturnRule::kAtOrAbove;
    ro.no_return_at_or_above_m = *o.no_return_at_or_above_m;
    if (auto s = ro.validate(); !s)
      Fail(role, MakeError(ErrorKind::kInvalidArgument, "--no-return-at-or-above-m: " + s.error().message));
  }
  if (!(o.log.replay_max_hz >= 0.0) || !std::isfinite(o.log.replay_max_hz))
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--replay-max-hz must be a finite number >= 0"));
  if (o.log.replay_max_hz > kMaxReplayHz)
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--replay-max-hz must be at most 1e6 (scans/s)"));
  if (o.log.replay_max_hz > 0.0 && (o.source != SourceKind::kLog || o.log.replay != ReplayMode::kFast))
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "--replay-max-hz applies to --source log --replay fast only (recorded replay keeps the "
                         "log's own timing)"));
}

void RunLaser(LaserCliOptions o, ShutdownSignal& shutdown) {
  const char* role = "laser";
  Validate(o);
  std::stop_source stop;
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.request_stop(); });
  // The model before DDS: options it refuses are refused before the process joins.
  auto builder = LaserModelBuilder::Create(o.model);
  if (!builder) Fail(role, builder.error());
  SensorModelPublisherOptions po;
  po.role = role;
  po.sensor_id = o.sensor_id;
  po.vehicle = o.vehicle;
  po.policy = o.source == SourceKind::kLog && o.log.replay == ReplayMode::kFast ? WritePolicy::kRetryUntilWritten
                                                                                : WritePolicy::kDropOnTimeout;
  // A ROS 2 scan is posed at its header stamp, and its model carries that stamp.
  po.stamp = o.source == SourceKind::kRos2 ? ModelStamp::kFromReading : ModelStamp::kAtPublication;
  po.wait_match_s = o.wait_match_s;
  po.wait_match_count = o.wait_match_count;
  po.codec = o.codec;
  SensorConnectionOptions co;
  co.publisher = po;
  co.rehandshake_after_s = o.rehandshake_after_s;
  // The participant and the writer, made again while DDS Security authenticated
  // neither with a fusion process; everything below goes on the participant that stays.
  auto connection = SensorConnection::Create(o.dds, co, stop.get_token());
  if (!connection) Fail(role, connection.error());
  DdsContext& ctx = (*connection)->context();
  SensorModelPublisher& publisher = (*connection)->publisher();
  LaserPipeline pipeline(o.sensor_id, std::move(*builder), publisher);
  // A replay or a simulated run says when it starts and how it ended, so that fusion
  // and the viewer tell a replay that reached its end from a sensor that failed.
  std::unique_ptr<SourceStatusPublisher> run_status;
  if (o.source != SourceKind::kRos2) {
    SourceStatusPublisherOptions so;
    so.sensor_id = o.sensor_id;
    so.source = o.source == SourceKind::kLog ? "log" : "sim";
    so.pose_source = o.source == SourceKind::kLog ? "recorded" : "sim";
    if (auto status = SourceStatusPublisher::Create(ctx, so)) {
      run_status = std::move(*status);
      run_status->publish(msg::SourceStat{});
    } else {
      std::fprintf(stderr, "tessera laser %s: no tessera/source_status writer, the end of the run goes to this log only: %s\n",
                   o.sensor_id.c_str(), status.error().ToString().c_str());
    }
  }
  switch (o.source) {
    case SourceKind::kSim:
      o.sim.max_scans = o.max_scans;
      RunSimLaserSource(o.sim, pipeline, stop.get_token());
      break;
    case SourceKind::kLog:
      o.log.max_scans = o.max_scans;
      if (o.no_return_at_or_above_m) {
        o.log.reader.no_return_rule = NoReturnRule::kAtOrAbove;
        o.log.reader.no_return_at_or_above_m = *o.no_return_at_or_above_m;
      }
      if (auto s = RunCarmenLogReplay(o.log, pipeline, stop.get_token()); !s) Fail(role, s.error());
      break;
    case SourceKind::kRos2: {
      Ros2ScanSourceOptions ro;
      ro.topic = o.ros_topic;
      ro.pose = *ToRos2PoseOptions(o.pose);  // checked by Validate()
      ro.max_scans = o.max_scans;
      SourceStatusPublisherOptions so;
      so.sensor_id = o.sensor_id;
      so.source = "ros2";
      so.pose_source = ToString(ro.pose.source);
      auto status = SourceStatusPublisher::Create(ctx, so);
      // Without it (a permissions file older than the topic) the counters reach this log
      // only; the readings still do their work.
      if (!status)
        std::fprintf(stderr, "tessera laser %s: no tessera/source_status writer, the input counters go to this log only: %s\n",
                     o.sensor_id.c_str(), status.error().ToString().c_str());
      auto c = RunRos2ScanSource(ctx, ro, pipeline, status ? status->get() : nullptr, stop.get_token());
      if (!c) Fail(role, c.error());
      std::fprintf(stderr,
                   "tessera laser %s: ROS 2 input: %llu scans received, %llu rejected, %llu without a transform, "
                   "%llu tilted, %llu posed late (after waiting for their transforms)\n",
                   o.sensor_id.c_str(), static_cast<unsigned long long>(c->received),
                   static_cast<unsigned long long>(c->rejected), static_cast<unsigned long long>(c->pose.no_transform),
                   static_cast<unsigned long long>(c->pose.tilted), static_cast<unsigned long long>(c->pose.late));
      break;
    }
  }
  publisher.finish();
  const LaserCounters c = pipeline.counters();
  if (run_status) {
    msg::SourceStat stat;
    stat.readings_received(c.published + c.scans_rejected);
    stat.readings_published(c.published);
    stat.readings_rejected(c.scans_rejected);
    run_status->publish(stat, stop.stop_requested() ? SourceState::kStopped : SourceState::kFinished);
  }
  std::fprintf(stderr,
               "tessera laser %s: stopping (published %llu, scans rejected %llu, invalid beams %llu, no-return beams "
               "%llu, beams beyond the model %llu, write timeouts %llu)\n",
               o.sensor_id.c_str(), static_cast<unsigned long long>(c.published),
               static_cast<unsigned long long>(c.scans_rejected), static_cast<unsigned long long>(c.beams_invalid),
               static_cast<unsigned long long>(c.beams_no_return),
               static_cast<unsigned long long>(c.beams_beyond_model), static_cast<unsigned long long>(c.write_failures));
}

}  // namespace

void AddLaserCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<LaserCliOptions>();
  CLI::App* cmd = app.add_subcommand("laser", "One laser range-finder: scans in, sensor models out on DDS");
  AddDdsOptions(*cmd, o->dds);
  AddChoiceOption(*cmd, "--source", o->source,
                  Choices<SourceKind>{{"sim", SourceKind::kSim}, {"log", SourceKind::kLog}, {"ros2", SourceKind::kRos2}},
                  "sim (built-in car park), log (CARMEN log) or ros2 (sensor_msgs/LaserScan)");
  cmd->add_option("--ros-topic", o->ros_topic, "ros2: DDS topic of the LaserScan (ROS 2 /scan is rt/scan)");
  AddRos2PoseOptions(*cmd, o->pose, "ros2");
  cmd->add_option("--log", o->log.log_path, "CARMEN log (.log or .log.gz); needed by --source log (default: none)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sensor-id", o->sensor_id, "unique id of this sensor (DDS key)")->required();
  cmd->add_option("--vehicle", o->vehicle,
                  "the vehicle this sensor rides on, a ROS 2 name token: fusion publishes a map window following "
                  "it on rt/NAME/map and rt/NAME/map_updates (default: none)")
      ->check(VehicleNameCheck());
  cmd->add_option("--corner", o->sim.corner, "sim: mount corner 0 front-left, 1 rear-left, 2 rear-right, 3 front-right")
      ->check(FiniteIn(0, 3));
  cmd->add_option("--epoch-ns", o->sim.epoch_ns, "sim: vehicle clock origin (ns since the Unix epoch; 0: now)")
      ->check(FiniteIn(0, 9.2e18));
  cmd->add_option("--rate-hz", o->sim.rate_hz, "sim: scan rate (Hz)")->check(FiniteIn(0.1, 75.0));
  AddChoiceOption(*cmd, "--replay", o->log.replay,
                  Choices<ReplayMode>{{"recorded", ReplayMode::kRecorded}, {"fast", ReplayMode::kFast}},
                  "log: recorded (recorded rate) or fast (paced by fusion)");
  // Checked by Validate(), with what it applies to.
  cmd->add_option("--replay-max-hz", o->log.replay_max_hz,
                  "log, fast replay: at most this many scans per second (Hz; 0: no cap; still lossless)");
  cmd->add_option("--max-scans", o->max_scans, "stop after this many published scans (0: no limit)")
      ->check(FiniteIn(0, 9.2e18));
  cmd->add_option("--skip-scans", o->log.skip_scans,
                  "log: skip the log's first N scans, e.g. to resume a replay after a crash (--max-scans counts "
                  "after them)")
      ->check(FiniteIn(0, 9.2e18));
  cmd->add_option("--no-return-at-or-above-m", o->no_return_at_or_above_m,
                  "log: readings at or above this range (m, finite, > 0) are no return, for a sensor whose "
                  "no-return code the reader cannot detect (default: the known codes and the code detected in "
                  "the log: a value above every other reading that recurs exactly in many scans)")
      ->check(FiniteIn(0.0, 1e4, IntervalEnds::kOpenLow));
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
  // The model's ranges are DiracModelOptions::validate()'s.
  cmd->add_option("--prior-empty", o->model.model.prior_empty, "Dirac model: prior probability that a cell is empty (u)")
      ->check(FiniteIn(0.0, 1.0, IntervalEnds::kOpen));
  cmd->add_option("--p-on", o->model.model.p_on, "Dirac model: probability that a reading is correct")
      ->check(FiniteIn(0.0, 1.0));
  cmd->add_option("--range-cell-m", o->model.model.range_cell_m, "radial cell size of the model (m)")
      ->check(FiniteIn(0.001, 10.0));
  AddChoiceOption(*cmd, "--elementary", o->model.elementary, {"dirac", "gaussian", "short-reflection"},
                  "elementary model: dirac (closed form), gaussian or short-reflection");
  cmd->add_option("--sigma-m", o->model.sigma_m, "gaussian models: range noise sigma (m)")->check(FiniteIn(0.0, 1000.0));
  AddChoiceOption(*cmd, "--no-return", o->model.model.no_return,
                  Choices<NoReturnPolicy>{{"discard", NoReturnPolicy::kDiscard},
                                          {"no-impact", NoReturnPolicy::kNoImpact}},
                  "discard (unknown) or no-impact (free along the beam)");
  cmd->callback([o, cmd, &shutdown] {
    o->pose_options_given = AnyRos2PoseOptionGiven(*cmd);
    RunLaser(*o, shutdown);
  });
}

}  // namespace tessera
