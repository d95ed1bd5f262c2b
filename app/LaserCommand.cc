// `tessera laser`: one process per laser. Takes scans from the simulator or a
// CARMEN log, turns each into its Dirac inverse sensor model and publishes it on
// tessera/sensor_model.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include "Ros2LaserScanPubSubTypes.h"
#include "SensorModelPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/SensorPacing.h"
#include "app/ShutdownSignal.h"
#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/TelemetricScanModel.h"
#include "components/VehiclePath.h"
#include "dds/KeyGuardedType.h"
#include "dds/Ros2ScanCodec.h"
#include "dds/SensorModelCodec.h"

namespace tessera {

namespace {

enum class SourceKind { kSim, kLog, kRos2 };
enum class ReplayMode { kFast, kRecorded };

struct LaserCliOptions {
  DdsOptions dds;
  SourceKind source = SourceKind::kSim;
  std::string log_path;
  std::string sensor_id;
  int corner = 0;
  int64_t epoch_ns = 0;  // vehicle clock origin shared by the simulated sensors of one car
  double rate_hz = 10.0;
  ReplayMode replay = ReplayMode::kRecorded;
  int64_t max_scans = 0;  // 0: no limit
  // log: scans of the log read and not published before the first one that is
  // (resuming a replay after a crash: fusion's samples_fused says how many it fused).
  int64_t skip_scans = 0;
  // log, fast replay: at most this many scans per second (0: no cap). Still lossless
  // and paced by fusion below the cap; a replay that must last a while (a crash test
  // that kills a process mid-replay) sets it, since uncapped it ends in under a second.
  double replay_max_hz = 0.0;
  std::string ros_topic = kRos2ScanTopic;
  std::vector<double> pose_world_vehicle = {0.0, 0.0, 0.0};  // ros2: x_m, y_m, yaw_rad (no tf here)
  std::vector<double> mount_vehicle_sensor = {0.0, 0.0, 0.0};
  double wait_match_s = 30.0;
  DiracModelOptions model;
  // dirac: the closed form (eq. 7-8); gaussian / short-reflection: the general model
  // (eq. 4, 6) with sigma_m, for sensors whose noise matters at the cell size.
  std::string elementary = "dirac";
  double sigma_m = 0.027;
  SensorModelCodecOptions codec;
};

// Live sensors drop (and count) a model fusion cannot take in time: a stale scan is
// worth less than the next one. A log replayed fast retries: every scan gets in.
enum class WritePolicy { kDropOnTimeout, kRetryUntilWritten };

struct LaserCounters {
  uint64_t published = 0, scans_rejected = 0, beams_invalid = 0, beams_no_return = 0, write_failures = 0;
};

class Publisher {
 public:
  Publisher(const LaserCliOptions& o, dds::DataWriter* w, const ShutdownSignal& shutdown, WritePolicy policy,
            std::unique_ptr<TelemetricScanModel> general)
      : o_(o), writer_(w), shutdown_(shutdown), policy_(policy), general_(std::move(general)) {}
  // Builds, encodes and writes one scan's model. Bad scans are counted and dropped.
  void publish(const LaserScan& scan) {
    ModelBuildStats stats;
    auto model = general_ ? general_->build(scan, &stats) : BuildDiracModel(scan, o_.model, &stats);
    c_.beams_invalid += static_cast<uint64_t>(stats.beams_invalid);
    c_.beams_no_return += static_cast<uint64_t>(stats.beams_no_return);
    if (!model) {
      ++c_.scans_rejected;
      std::fprintf(stderr, "tessera laser %s: scan dropped: %s\n", o_.sensor_id.c_str(), model.error().ToString().c_str());
      return;
    }
    SensorModelSample s;
    s.sensor_id = o_.sensor_id;
    s.sequence = ++sequence_;
    s.stamp_ns = NowNs();
    s.T_vehicle_sensor = scan.T_vehicle_sensor;
    s.T_world_vehicle = scan.T_world_vehicle;
    s.model = std::move(*model);
    if (auto st = EncodeSensorModel(s, o_.codec, msg_); !st) {
      ++c_.scans_rejected;
      std::fprintf(stderr, "tessera laser %s: scan dropped: %s\n", o_.sensor_id.c_str(), st.error().ToString().c_str());
      return;
    }
    if (policy_ == WritePolicy::kRetryUntilWritten) waitForFusion();
    for (int attempt = 0; !writer_->write(&msg_); ++attempt) {
      ++c_.write_failures;
      // One line per dropped scan (at most two a second: each write blocks first), and
      // one per blocked scan of a lossless replay, with the time since start, so a log
      // shows when the link or fusion fell behind.
      const double t_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      if (policy_ == WritePolicy::kDropOnTimeout)
        std::fprintf(stderr,
                     "tessera laser %s: scan %llu dropped at %.1f s: write timed out, the history is full of models "
                     "fusion has not acknowledged (%llu write timeouts so far)\n",
                     o_.sensor_id.c_str(), static_cast<unsigned long long>(s.sequence), t_s,
                     static_cast<unsigned long long>(c_.write_failures));
      else if (attempt == 0)
        std::fprintf(stderr, "tessera laser %s: scan %llu blocked at %.1f s: fusion has not acknowledged the history; "
                     "retrying until it does\n",
                     o_.sensor_id.c_str(), static_cast<unsigned long long>(s.sequence), t_s);
      if (policy_ == WritePolicy::kDropOnTimeout || shutdown_.requested()) return;
      // Retrying is not stopping: without this, 1 s of blocked writes (a killed fusion
      // still matched until its lease expires) marks the sensor stale at every fusion.
      writer_->assert_liveliness();
    }
    ++c_.published;
  }
  // A lossless replay whose fusion went away would write into nothing (a reliable
  // writer with no reader accepts every sample at once): while fusion restarts after
  // a crash, wait for it instead. (While a killed fusion is still matched, until its
  // participant lease expires, 20 s by default, write() blocks on the full history
  // and the retry loop above waits the same way.) A replay that never had a fusion
  // publishes anyway, as before (RunLaser's message).
  void waitForFusion() {
    dds::PublicationMatchedStatus st;
    auto lost = [&] {
      return writer_->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK && st.current_count == 0 &&
             st.total_count > 0;
    };
    if (!lost() || shutdown_.requested()) return;
    std::fprintf(stderr, "tessera laser %s: fusion went away: waiting for one to match (fast replay loses no scan)\n",
                 o_.sensor_id.c_str());
    while (!shutdown_.requested() && lost()) {
      writer_->assert_liveliness();  // MANUAL_BY_TOPIC, 1 s lease: the process still runs
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!shutdown_.requested())
      std::fprintf(stderr, "tessera laser %s: a fusion process matched: the replay goes on\n", o_.sensor_id.c_str());
  }
  const LaserCounters& counters() const { return c_; }
  dds::DataWriter& writer() { return *writer_; }

 private:
  const LaserCliOptions& o_;
  dds::DataWriter* writer_;
  const ShutdownSignal& shutdown_;
  WritePolicy policy_;
  std::unique_ptr<TelemetricScanModel> general_;  // null: Dirac closed form
  msg::SensorModel msg_;
  uint64_t sequence_ = 0;
  LaserCounters c_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

void RunSim(const LaserCliOptions& o, Publisher& pub, ShutdownSignal& shutdown) {
  static const SimWorld world = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  SimulatedLaserOptions lo;
  lo.seed = 1 + static_cast<uint64_t>(o.corner);  // fixed per sensor: replays are deterministic
  SimulatedLaser laser(world, lo, CornerMounts()[static_cast<size_t>(o.corner)]);
  const int64_t period_ns = static_cast<int64_t>(1e9 / o.rate_hz);
  const int64_t epoch = o.epoch_ns != 0 ? o.epoch_ns : NowNs();
  std::fprintf(stderr, "tessera laser %s: simulated SICK LMS-291 at corner %d, %.1f Hz, seed %llu\n",
               o.sensor_id.c_str(), o.corner, o.rate_hz, static_cast<unsigned long long>(lo.seed));
  int64_t k = std::max<int64_t>(0, (NowNs() - epoch) / period_ns + 1);
  while (!shutdown.requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.counters().published) < o.max_scans)) {
    const int64_t tick_ns = epoch + k * period_ns;
    const int64_t wait = tick_ns - NowNs();
    if (wait > 0)
      SleepUntilOrShutdown(std::chrono::steady_clock::now() + std::chrono::nanoseconds(wait), shutdown, pub.writer());
    if (shutdown.requested()) break;
    const double t_s = static_cast<double>(tick_ns - epoch) * 1e-9;
    pub.publish(laser.scan(path.at(t_s), t_s));
    // Skip ticks we are late for rather than bunching up (a real sensor does not wait).
    k = std::max(k + 1, (NowNs() - epoch) / period_ns + 1);
  }
}

void RunLog(const LaserCliOptions& o, Publisher& pub, ShutdownSignal& shutdown) {
  auto reader = CarmenLogReader::Open(o.log_path);
  if (!reader) Fail("laser", reader.error());
  char pace[96] = "at the recorded rate";
  if (o.replay == ReplayMode::kFast && o.replay_max_hz > 0.0)
    std::snprintf(pace, sizeof pace, "as fast as fusion takes it, at most %.1f scans/s", o.replay_max_hz);
  else if (o.replay == ReplayMode::kFast)
    std::snprintf(pace, sizeof pace, "as fast as fusion takes it");
  std::fprintf(stderr, "tessera laser %s: replaying %s (%s)\n", o.sensor_id.c_str(), o.log_path.c_str(), pace);
  std::optional<double> first_stamp;
  const auto wall0 = std::chrono::steady_clock::now();
  // --replay-max-hz: scans past the skipped ones, and the time of the first of them
  // (skipping takes a while in a long log; the cap's clock starts after it).
  int64_t paced = 0;
  std::chrono::steady_clock::time_point pace0;
  uint64_t errors_reported = 0;
  int64_t skipped = 0;
  while (!shutdown.requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.counters().published) < o.max_scans)) {
    std::optional<CarmenScan> s = reader->nextScan();
    for (; errors_reported < reader->errors().size(); ++errors_reported)
      std::fprintf(stderr, "tessera laser %s: %s: %s\n", o.sensor_id.c_str(), o.log_path.c_str(),
                   reader->errors()[errors_reported].error.ToString().c_str());
    if (!s) break;
    if (skipped < o.skip_scans) {  // before the recorded-rate clock starts: resuming goes on at once
      ++skipped;
      continue;
    }
    if (o.replay == ReplayMode::kRecorded) {
      if (!first_stamp) first_stamp = s->scan.stamp_s;
      SleepUntilOrShutdown(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(s->scan.stamp_s - *first_stamp)),
                           shutdown, pub.writer());
    } else if (o.replay_max_hz > 0.0) {
      // Scan k no earlier than k / max_hz s after the first: never faster than the
      // cap on average; below it, back-pressure paces the replay as without a cap.
      if (paced == 0) pace0 = std::chrono::steady_clock::now();
      SleepUntilOrShutdown(pace0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(static_cast<double>(paced) / o.replay_max_hz)),
                           shutdown, pub.writer());
      ++paced;
    }
    // Fast replay is paced by back-pressure: write() blocks while fusion's queue is full.
    pub.publish(s->scan);
  }
  if (reader->readError()) std::fprintf(stderr, "tessera laser %s: %s\n", o.sensor_id.c_str(), reader->readError()->ToString().c_str());
  const CarmenStats& st = reader->stats();
  std::fprintf(stderr, "tessera laser %s: log done: %llu lines, %llu scans (%lld skipped), %llu malformed\n",
               o.sensor_id.c_str(), static_cast<unsigned long long>(st.lines), static_cast<unsigned long long>(st.scans),
               static_cast<long long>(skipped), static_cast<unsigned long long>(st.malformed));
}

// ROS 2 LaserScan in: every sample on the topic becomes one model. LaserScan has no
// pose, so the vehicle pose and the mount are options (a tf listener is future work).
void RunRos2(const LaserCliOptions& o, DdsContext& ctx, Publisher& pub, ShutdownSignal& shutdown) {
  auto reader = ctx.createReaderOn(TopicKind::kRos2Scan, o.ros_topic,
                                   dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  if (!reader) Fail("laser", reader.error());
  const Pose2 T_world_vehicle{o.pose_world_vehicle[0], o.pose_world_vehicle[1], o.pose_world_vehicle[2]};
  const Pose2 T_vehicle_sensor{o.mount_vehicle_sensor[0], o.mount_vehicle_sensor[1], o.mount_vehicle_sensor[2]};
  std::fprintf(stderr, "tessera laser %s: subscribed to ROS 2 LaserScan on %s\n", o.sensor_id.c_str(), o.ros_topic.c_str());
  dds::GuardCondition stop;
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
  dds::WaitSet ws;
  (*reader)->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  ws.attach_condition((*reader)->get_statuscondition());
  ws.attach_condition(stop);
  sensor_msgs::msg::dds_::LaserScan_ in;
  uint64_t rejected = 0;
  while (!shutdown.requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.counters().published) < o.max_scans)) {
    dds::ConditionSeq active;
    ws.wait(active, eprosima::fastrtps::Duration_t(1, 0));
    dds::SampleInfo info;
    for (TakeResult t; (t = TakeNext(*reader, in, info)) != TakeResult::kNone;) {
      auto scan = t == TakeResult::kSample
                      ? LaserScanFromRos2(in)
                      : Expected<LaserScan>(MakeError(ErrorKind::kParse, "payload could not be deserialized"));
      if (!scan) {
        ++rejected;
        std::fprintf(stderr, "tessera laser %s: LaserScan rejected (%llu so far): %s\n", o.sensor_id.c_str(),
                     static_cast<unsigned long long>(rejected), scan.error().ToString().c_str());
        continue;
      }
      scan->T_world_vehicle = T_world_vehicle;
      scan->T_vehicle_sensor = T_vehicle_sensor;
      pub.publish(*scan);
    }
  }
}

void RunLaser(const LaserCliOptions& o, ShutdownSignal& shutdown) {
  const char* role = "laser";
  if (o.sensor_id.empty() || o.sensor_id.size() > 64)
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--sensor-id must have 1..64 characters"));
  if (auto s = o.model.validate(); !s) Fail(role, s.error());
  if (o.source == SourceKind::kLog && o.log_path.empty())
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--source log needs --log PATH"));
  if (o.skip_scans < 0) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--skip-scans must be >= 0"));
  if (o.skip_scans > 0 && o.source != SourceKind::kLog)
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--skip-scans applies to --source log only"));
  if (!(o.replay_max_hz >= 0.0) || !std::isfinite(o.replay_max_hz))
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--replay-max-hz must be a finite number >= 0"));
  if (o.replay_max_hz > 0.0 && (o.source != SourceKind::kLog || o.replay != ReplayMode::kFast))
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "--replay-max-hz applies to --source log --replay fast only (recorded replay keeps the "
                         "log's own timing)"));
  auto ctx = DdsContext::Create(o.dds);
  if (!ctx) Fail(role, ctx.error());
  auto writer = (*ctx)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
  if (!writer) Fail(role, writer.error());
  if (!WaitForMatch(*writer, 1, o.wait_match_s))
    std::fprintf(stderr, "tessera laser %s: no fusion process matched within %.0f s; publishing anyway\n",
                 o.sensor_id.c_str(), o.wait_match_s);
  else if (o.wait_match_s > 0)
    std::fprintf(stderr, "tessera laser %s: a fusion process matched; publishing\n", o.sensor_id.c_str());
  // Discovery is two-sided: the writer may see the reader before the reader has
  // matched the writer, and a volatile reader drops what arrives before that.
  // Measured on loopback the gap is a few ms; 300 ms covers a loaded machine.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::unique_ptr<TelemetricScanModel> general;
  if (o.elementary != "dirac") {
    TelemetricModelOptions to;
    auto kind = ParseElementaryModel(o.elementary);
    if (!kind) Fail(role, kind.error());
    to.elementary = *kind;
    to.sigma_m = o.sigma_m;
    to.prior_empty = o.model.prior_empty;
    to.p_on = o.model.p_on;
    to.cell_m = o.model.range_cell_m;
    // Long enough for any sensor here (the SICK's 81.91 m; logs' codes are below).
    to.cells = static_cast<int>(std::ceil(81.91 / o.model.range_cell_m));
    auto m = TelemetricScanModel::Create(to, o.model.no_return);
    if (!m) Fail(role, m.error());
    general = std::make_unique<TelemetricScanModel>(std::move(*m));
  }
  Publisher pub(o, *writer, shutdown,
                o.source == SourceKind::kLog && o.replay == ReplayMode::kFast ? WritePolicy::kRetryUntilWritten
                                                                               : WritePolicy::kDropOnTimeout,
                std::move(general));
  switch (o.source) {
    case SourceKind::kSim: RunSim(o, pub, shutdown); break;
    case SourceKind::kLog: RunLog(o, pub, shutdown); break;
    case SourceKind::kRos2: RunRos2(o, **ctx, pub, shutdown); break;
  }
  // Let reliable delivery finish before the participant goes away (bounded: fusion may be gone).
  (*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(shutdown.requested() ? 1 : 5, 0));
  const LaserCounters& c = pub.counters();
  std::fprintf(stderr,
               "tessera laser %s: stopping (published %llu, scans rejected %llu, invalid beams %llu, no-return beams "
               "%llu, write timeouts %llu)\n",
               o.sensor_id.c_str(), static_cast<unsigned long long>(c.published),
               static_cast<unsigned long long>(c.scans_rejected), static_cast<unsigned long long>(c.beams_invalid),
               static_cast<unsigned long long>(c.beams_no_return), static_cast<unsigned long long>(c.write_failures));
}

}  // namespace

void AddLaserCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<LaserCliOptions>();
  CLI::App* cmd = app.add_subcommand("laser", "One laser range-finder: scans in, sensor models out on DDS");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--source", o->source, "sim (built-in car park), log (CARMEN log) or ros2 (sensor_msgs/LaserScan)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, SourceKind>{
          {"sim", SourceKind::kSim}, {"log", SourceKind::kLog}, {"ros2", SourceKind::kRos2}}));
  cmd->add_option("--ros-topic", o->ros_topic, "ros2: DDS topic of the LaserScan (ROS 2 /scan is rt/scan)");
  cmd->add_option("--pose", o->pose_world_vehicle, "ros2: vehicle pose in the world: x_m y_m yaw_rad")->expected(3);
  cmd->add_option("--mount", o->mount_vehicle_sensor, "ros2: sensor mount on the vehicle: x_m y_m yaw_rad")->expected(3);
  cmd->add_option("--log", o->log_path, "CARMEN log (.log or .log.gz)")->check(CLI::ExistingFile);
  cmd->add_option("--sensor-id", o->sensor_id, "unique id of this sensor (DDS key)")->required();
  cmd->add_option("--corner", o->corner, "sim: mount corner 0 front-left, 1 rear-left, 2 rear-right, 3 front-right")
      ->check(CLI::Range(0, 3));
  cmd->add_option("--epoch-ns", o->epoch_ns, "sim: vehicle clock origin (ns since the Unix epoch; default now)");
  cmd->add_option("--rate-hz", o->rate_hz, "sim: scan rate (Hz)")->check(CLI::Range(0.1, 75.0));
  cmd->add_option("--replay", o->replay, "log: recorded (recorded rate) or fast (paced by fusion)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, ReplayMode>{{"fast", ReplayMode::kFast}, {"recorded", ReplayMode::kRecorded}}));
  cmd->add_option("--replay-max-hz", o->replay_max_hz,
                  "log, fast replay: at most this many scans per second (0: no cap; still lossless)");
  cmd->add_option("--max-scans", o->max_scans, "stop after this many published scans (0: no limit)");
  cmd->add_option("--skip-scans", o->skip_scans,
                  "log: skip the log's first N scans, e.g. to resume a replay after a crash (--max-scans counts "
                  "after them)");
  cmd->add_option("--wait-match-s", o->wait_match_s, "wait this long for a fusion process before publishing");
  cmd->add_option("--prior-empty", o->model.prior_empty, "Dirac model: prior probability that a cell is empty (u)");
  cmd->add_option("--p-on", o->model.p_on, "Dirac model: probability that a reading is correct");
  cmd->add_option("--range-cell-m", o->model.range_cell_m, "radial cell size of the model (m)");
  cmd->add_option("--elementary", o->elementary, "elementary model: dirac (closed form), gaussian or short-reflection")
      ->check(CLI::IsMember({"dirac", "gaussian", "short-reflection"}));
  cmd->add_option("--sigma-m", o->sigma_m, "gaussian models: range noise sigma (m)");
  cmd->add_option("--no-return", o->model.no_return, "discard (unknown) or no-impact (free along the beam)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, NoReturnPolicy>{
          {"discard", NoReturnPolicy::kDiscard}, {"no-impact", NoReturnPolicy::kNoImpact}}));
  cmd->callback([o, &shutdown] { RunLaser(*o, shutdown); });
}

}  // namespace tessera
