#include "bench/FusionBenchmark.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "SensorModelPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "bench/BenchClock.h"
#include "components/DiracModel.h"
#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"
#include "dds/DdsContext.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorModelCodec.h"
#include "fusion/GridFuser.h"
#include "fusion/ModelFootprint.h"
#include "fusion/ShardPartition.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

namespace {

// utime + stime of a process, in seconds.
double CpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream in(s.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {  // fields 14, 15: utime, stime (man 5 proc)
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Peak resident set (VmHWM) of a process, in MB.
double PeakRssMb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

std::vector<std::vector<msg::SensorModel>> PrecomputeModels(int ticks, double rate_hz) {
  static const SimWorld world = SimWorld::ParkingLot();
  const VehiclePath path = VehiclePath::DefaultLoop();
  std::vector<std::vector<msg::SensorModel>> out(4);
  for (int corner = 0; corner < 4; ++corner) {
    SimulatedLaserOptions lo;
    lo.seed = 1 + static_cast<uint64_t>(corner);
    SimulatedLaser laser(world, lo, CornerMounts()[static_cast<size_t>(corner)]);
    for (int k = 0; k < ticks; ++k) {
      const double t_s = k / rate_hz;
      const LaserScan scan = laser.scan(path.at(t_s), t_s);
      auto model = BuildDiracModel(scan, DiracModelOptions{});
      if (!model) continue;
      SensorModelSample s;
      s.sensor_id = "bench";
      s.sequence = 1;
      s.T_vehicle_sensor = scan.T_vehicle_sensor;
      s.T_world_vehicle = scan.T_world_vehicle;
      s.model = std::move(*model);
      msg::SensorModel m;
      if (EncodeSensorModel(s, {}, m)) out[static_cast<size_t>(corner)].push_back(std::move(m));
    }
  }
  return out;
}

// Vehicle v's car park: the grid of kVehicleSpacingM squares filled row by row.
Pose2 VehicleOffset(int v, int vehicles) {
  const int columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(vehicles))));
  return {(v % columns) * kVehicleSpacingM, (v / columns) * kVehicleSpacingM, 0.0};
}
Pose2 Offset(const Pose2& T_world_vehicle, const Pose2& offset) {
  return {T_world_vehicle.x_m + offset.x_m, T_world_vehicle.y_m + offset.y_m, T_world_vehicle.yaw_rad};
}

// footprints[v][corner][j]: the cells model j of a corner covers on vehicle v, as
// fusion computes them (from the decoded model, at fusion's default cell).
using Footprints = std::vector<std::vector<std::vector<CellBounds>>>;
Footprints FootprintsOf(const std::vector<std::vector<msg::SensorModel>>& models, int vehicles) {
  const double cell_m = GridFuserOptions{}.cell_m;
  Footprints out(static_cast<size_t>(vehicles), std::vector<std::vector<CellBounds>>(models.size()));
  for (size_t c = 0; c < models.size(); ++c)
    for (const msg::SensorModel& m : models[c]) {
      auto sample = DecodeSensorModel(m);  // encoded by PrecomputeModels: decodes
      for (int v = 0; v < vehicles; ++v) {
        CellBounds fp;
        if (sample) {
          const Pose2 T_world_sensor =
              Offset(sample->T_world_vehicle, VehicleOffset(v, vehicles)) * sample->T_vehicle_sensor;
          fp = ModelFootprint(sample->model, T_world_sensor, cell_m);
        }
        out[static_cast<size_t>(v)][c].push_back(fp);
      }
    }
  return out;
}

// Sensor k of the run: vehicle k / per_vehicle, corner (k % per_vehicle) % 4.
struct SensorPlace {
  int vehicle, corner;
};
SensorPlace PlaceOf(int k, int per_vehicle) { return {k / per_vehicle, (k % per_vehicle) % 4}; }

struct StatusSnapshot {
  int64_t stamp_ns = 0;
  uint64_t fused = 0;
};

Error Environment(const std::string& message) { return MakeError(ErrorKind::kEnvironment, message); }

// The sensors' threads: each writes its corner's models at its phase until the end.
struct Publishing {
  std::atomic<uint64_t> attempts{0}, write_failures{0};
  std::mutex failures_mutex;
  std::vector<FusionWriteFailure> failures;
  static constexpr uint64_t kFailuresListed = 20;
  // written[i][j]: the writes of its corner's model j that sensor i's write() took.
  std::vector<std::vector<uint64_t>> written;

  void run(const FusionBenchmarkOptions& o, const std::vector<std::vector<msg::SensorModel>>& models,
           const std::vector<dds::DataWriter*>& writers, int64_t start_ns, int64_t end_ns) {
    const int64_t period_ns = static_cast<int64_t>(1e9 / o.rate_hz);
    const int sensors = static_cast<int>(writers.size());
    written.assign(writers.size(), {});
    std::vector<std::thread> threads;
    for (int i = 0; i < sensors; ++i) {
      threads.emplace_back([&, i] {
        const SensorPlace place = PlaceOf(i, o.sensors);
        const auto& mine = models[static_cast<size_t>(place.corner)];
        const int64_t count = static_cast<int64_t>(mine.size());
        std::vector<uint64_t>& took = written[static_cast<size_t>(i)];
        took.assign(mine.size(), 0);
        const Pose2 offset = VehicleOffset(place.vehicle, o.vehicles);
        // The vehicles start at different ticks of the loop, as well as in different car parks.
        const int64_t first = i + count * place.vehicle / o.vehicles;
        msg::SensorModel m;
        const std::string id = "bench-" + std::to_string(i);
        const int64_t phase = period_ns * i / sensors;
        for (int64_t k = 0;; ++k) {
          const int64_t t = start_ns + phase + k * period_ns;
          if (t >= end_ns) break;
          const int64_t wait = t - BenchWallClockNs();
          if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
          const size_t j = static_cast<size_t>((k + first) % count);
          m = mine[j];
          m.T_world_vehicle().x_m(m.T_world_vehicle().x_m() + offset.x_m);
          m.T_world_vehicle().y_m(m.T_world_vehicle().y_m() + offset.y_m);
          m.sensor_id(id);
          m.sequence_number(static_cast<uint64_t>(k + 1));
          m.stamp_ns(BenchWallClockNs());
          ++attempts;
          const int64_t write_ns = BenchWallClockNs();
          const ReturnCode_t rc = writers[static_cast<size_t>(i)]->write(&m, dds::HANDLE_NIL);
          if (rc == ReturnCode_t::RETCODE_OK) ++took[j];
          if (rc != ReturnCode_t::RETCODE_OK) {
            // When, how long it blocked and why, for the summary: a write refused at
            // once is not the back-pressure that a write timeout is.
            const uint64_t n = write_failures++;
            if (n < kFailuresListed) {
              std::lock_guard<std::mutex> lock(failures_mutex);
              failures.push_back({i, static_cast<double>(write_ns - start_ns) * 1e-9,
                                  static_cast<double>(BenchWallClockNs() - write_ns) * 1e-6, rc()});
            }
          }
        }
      });
    }
    for (auto& t : threads) t.join();
  }
};

}  // namespace

int FusionBenchmarkOptions::resolvedDomain() const { return domain_id != 0 ? domain_id : 200 + static_cast<int>(getpid() % 30); }

namespace {

// What the models written would have meant for each shard (FusionShardResult's
// filtered figures, FusionBenchmarkResult::super_tile_study), from their footprints.
struct ShardPrediction {
  std::vector<double> foreign_share, filtered_foreign_share;
  // The footprints' area in the shard's bands (ShardPartition::ownedBands) over their
  // whole area: its warp work against the unsharded fusion's, for the backends that
  // warp bands (GridFuser.h); summed over the shards, the work sharding duplicates.
  std::vector<double> band_area_share;
  double straddling_share = 0.0;
};
ShardPrediction Predict(const FusionBenchmarkOptions& o, const Footprints& footprints,
                        const std::vector<std::vector<uint64_t>>& written, int super_tile_chunks) {
  std::vector<ShardPartition> parts;
  for (int i = 0; i < o.shards; ++i) parts.emplace_back(ShardPartitionOptions{i, o.shards, super_tile_chunks});
  std::vector<double> foreign(static_cast<size_t>(o.shards), 0.0), delivered(foreign), delivered_foreign(foreign);
  std::vector<double> band_area(foreign);
  std::vector<CellBounds> bands;
  double total = 0.0, straddling = 0.0, area = 0.0;
  for (size_t k = 0; k < written.size(); ++k) {
    const SensorPlace place = PlaceOf(static_cast<int>(k), o.sensors);
    const auto& fps = footprints[static_cast<size_t>(place.vehicle)][static_cast<size_t>(place.corner)];
    for (size_t j = 0; j < written[k].size() && j < fps.size(); ++j) {
      const double w = static_cast<double>(written[k][j]);
      if (w == 0.0) continue;
      // The transport's filter: the shards a footprint touches.
      const ShardSet touched = parts[0].shardsTouching(fps[j]);
      total += w;
      straddling += touched.count() > 1 ? w : 0.0;
      auto area_of = [](const CellBounds& b) {
        return static_cast<double>(b.max_x - b.min_x) * static_cast<double>(b.max_y - b.min_y);
      };
      area += w * area_of(fps[j]);
      for (int i = 0; i < o.shards; ++i) {
        const size_t s = static_cast<size_t>(i);
        if (!touched.test(s)) {
          foreign[s] += w;
          continue;
        }
        delivered[s] += w;
        // The fuser's own test, on what the filter let through.
        if (!parts[s].touches(fps[j])) delivered_foreign[s] += w;
        parts[s].ownedBands(fps[j], bands);
        for (const CellBounds& b : bands) band_area[s] += w * area_of(b);
      }
    }
  }
  ShardPrediction p;
  for (int i = 0; i < o.shards; ++i) {
    const size_t s = static_cast<size_t>(i);
    p.foreign_share.push_back(total > 0 ? foreign[s] / total : 0.0);
    p.filtered_foreign_share.push_back(delivered[s] > 0 ? delivered_foreign[s] / delivered[s] : 0.0);
    p.band_area_share.push_back(area > 0 ? band_area[s] / area : 0.0);
  }
  p.straddling_share = total > 0 ? straddling / total : 0.0;
  return p;
}

// The sharded run's totals (FusionBenchmarkResult's comment): shard 0's result with
// the other shards' counts, CPU and memory added.
FusionBenchmarkResult Combine(std::vector<FusionBenchmarkResult> per_shard) {
  FusionBenchmarkResult r = std::move(per_shard.front());
  double cpu_ms = r.fusion_cpu_ms_per_model * static_cast<double>(r.fused);
  for (size_t i = 1; i < per_shard.size(); ++i) {
    const FusionBenchmarkResult& s = per_shard[i];
    r.fused += s.fused;
    r.rejected += s.rejected;
    r.dropped += s.dropped - s.write_failures;  // the failed writes are counted once
    r.in_flight_end += s.in_flight_end;
    r.fused_per_s += s.fused_per_s;
    r.cpu_percent += s.cpu_percent;
    r.rss_mb += s.rss_mb;
    cpu_ms += s.fusion_cpu_ms_per_model * static_cast<double>(s.fused);
  }
  r.fusion_cpu_ms_per_model = r.fused > 0 ? cpu_ms / static_cast<double>(r.fused) : 0.0;
  return r;
}

}  // namespace

Expected<FusionBenchmarkResult> RunFusionBenchmark(const FusionBenchmarkOptions& o, const SpawnFusionProcess& spawn) {
  if (o.sensors < 1 || o.sensors > 1000) return MakeError(ErrorKind::kInvalidArgument, "--sensors must be in 1..1000");
  if (o.vehicles < 1 || o.vehicles > 1000 || o.sensors * o.vehicles > 1000)
    return MakeError(ErrorKind::kInvalidArgument, "--vehicles must be in 1..1000, with at most 1000 sensors in all");
  if (o.shards < 1 || o.shards > 16) return MakeError(ErrorKind::kInvalidArgument, "--shards must be in 1..16");
  const int domain = o.resolvedDomain();
  const auto models = PrecomputeModels(o.ticks, o.rate_hz);
  for (const auto& m : models)
    if (m.empty()) return Environment("no simulated scan could be modelled");
  const Footprints footprints = o.shards > 1 ? FootprintsOf(models, o.vehicles) : Footprints{};

  // One fusion process per shard, each with its stats file; sharded, each one's status
  // is keyed "fusion-I-of-N" (tessera fusion --shard).
  struct Child {
    std::unique_ptr<FusionProcess> process;
    std::filesystem::path stats;
    std::string fusion_id = "fusion";
  };
  std::vector<Child> children;
  for (int i = 0; i < o.shards; ++i) {
    Child c;
    c.stats = std::filesystem::temp_directory_path() /
              ("tessera-bench-fusion-" + std::to_string(getpid()) + (o.shards > 1 ? "-" + std::to_string(i) : "") +
               ".json");
    std::vector<std::string> fusion_args = {"tessera", "fusion", "--domain", std::to_string(domain),
                                            "--backend", o.backend, "--overflow", o.overflow,
                                            "--lanes", std::to_string(o.lanes), "--cpu-simd", o.cpu_simd,
                                            "--status-hz", "4",
                                            "--stats-json", c.stats.string()};
    if (o.prefault_mb) fusion_args.insert(fusion_args.end(), {"--prefault-mb", std::to_string(*o.prefault_mb)});
    if (o.max_batch) fusion_args.insert(fusion_args.end(), {"--max-batch", std::to_string(*o.max_batch)});
    // fusion refuses the gl backend's options with another backend.
    if (o.backend == "gl") fusion_args.insert(fusion_args.end(), {"--gl-filter", o.gl_filter, "--gl-grid", o.gl_grid});
    if (o.shards > 1) {
      const std::string shard = std::to_string(i) + "/" + std::to_string(o.shards);
      fusion_args.insert(fusion_args.end(), {"--shard", shard, "--shard-delivery", o.shard_delivery});
      c.fusion_id = "fusion-" + std::to_string(i) + "-of-" + std::to_string(o.shards);
    }
    auto fusion_or = spawn(fusion_args);
    if (!fusion_or) return fusion_or.error();
    c.process = std::move(*fusion_or);
    children.push_back(std::move(c));
  }
  auto exited = [&]() -> std::optional<Error> {
    for (Child& c : children)
      if (c.process->poll()) return Environment("fusion exited with status " + std::to_string(c.process->exitStatus()));
    return std::nullopt;
  };

  DdsOptions dopt;
  dopt.domain_id = domain;
  dopt.participant_name = "tessera-bench-fusion";
  auto ctx = DdsContext::Create(dopt);
  if (!ctx) return ctx.error();
  std::vector<dds::DataWriter*> writers;
  for (int i = 0; i < o.sensors * o.vehicles; ++i) {
    auto w = (*ctx)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
    if (!w) return w.error();
    writers.push_back(*w);
  }
  auto status_reader = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_reader) return status_reader.error();
  for (dds::DataWriter* w : writers) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!WaitForMatch(w, o.shards, 0.25)) {
      if (auto e = exited()) return *e;
      if (std::chrono::steady_clock::now() > deadline) return Environment("fusion did not match within 60 s");
    }
  }

  std::map<std::string, StatusSnapshot> last;  // by fusion_id
  auto latest_status = [&]() {
    msg::FusionStatus st;
    dds::SampleInfo info;
    while (TakeNext(*status_reader, st, info) == TakeResult::kSample)
      last[st.fusion_id().to_string()] = {st.stamp_ns(), st.samples_fused()};
    return last;
  };
  auto cpu_seconds = [&]() {
    std::vector<double> cpu;
    for (const Child& c : children) cpu.push_back(CpuSeconds(c.process->pid()));
    return cpu;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // a status sample before the start
  const auto s0 = latest_status();
  const std::vector<double> cpu0 = cpu_seconds();
  const double self_cpu0 = CpuSeconds(getpid());
  const int64_t start_ns = BenchWallClockNs() + 100 * 1000 * 1000;
  const int64_t end_ns = start_ns + static_cast<int64_t>(o.duration_s * 1e9);
  Publishing publishing;
  publishing.run(o, models, writers, start_ns, end_ns);
  const double wall_s = static_cast<double>(BenchWallClockNs() - start_ns) * 1e-9;
  const std::vector<double> cpu1 = cpu_seconds();
  const double self_cpu1 = CpuSeconds(getpid());
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the status that covers the end
  const auto s1 = latest_status();
  std::vector<double> rss_mb;
  for (const Child& c : children) rss_mb.push_back(PeakRssMb(c.process->pid()));
  for (dds::DataWriter* w : writers) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  std::vector<int> status;
  for (Child& c : children) status.push_back(c.process->stop(30.0));

  std::vector<FusionBenchmarkResult> per_shard;
  for (size_t i = 0; i < children.size(); ++i) {
    std::ifstream stats_in(children[i].stats);
    nlohmann::json fs = nlohmann::json::parse(stats_in, nullptr, /*allow_exceptions=*/false);
    std::filesystem::remove(children[i].stats);
    if (status[i] != 0 || !fs.is_object()) return Environment("fusion exited with status " + std::to_string(status[i]));
    FusionRunMeasurements m;
    m.sensors = o.sensors * o.vehicles;
    m.write_attempts = publishing.attempts.load();
    m.write_failures = publishing.write_failures.load();
    m.publishing_s = wall_s;
    const auto a = s0.find(children[i].fusion_id), b = s1.find(children[i].fusion_id);
    if (a != s0.end() && b != s1.end()) {
      m.status_span_s = static_cast<double>(b->second.stamp_ns - a->second.stamp_ns) * 1e-9;
      m.status_fused = b->second.fused - a->second.fused;
    }
    m.fusion_cpu_s = cpu1[i] - cpu0[i];
    m.publishers_cpu_s = self_cpu1 - self_cpu0;
    m.fusion_rss_mb = rss_mb[i];
    per_shard.push_back(SummariseFusionRun(m, std::move(fs)));
  }
  std::vector<FusionShardResult> shards;
  for (size_t i = 0; i < per_shard.size(); ++i) {
    const FusionBenchmarkResult& s = per_shard[i];
    const nlohmann::json& fs = s.fusion_stats;
    const double received = fs.value("received", 0.0), foreign = fs.value("received_foreign", 0.0);
    FusionShardResult shard;
    shard.shard = static_cast<int>(i);
    shard.received_per_s = wall_s > 0 ? received / wall_s : 0.0;
    shard.fused_per_s = s.fused_per_s;
    shard.cpu_ms_per_model = s.fusion_cpu_ms_per_model;
    const double judged = static_cast<double>(s.fused) + foreign;
    shard.foreign_share = judged > 0 ? foreign / judged : 0.0;
    shard.cells_warped_per_model = s.fused > 0 ? fs.value("cells_warped", 0.0) / static_cast<double>(s.fused) : 0.0;
    shard.filtered_received_share = 1.0;
    shard.delivery = fs.contains("shard") ? fs["shard"].value("delivery", std::string("every")) : "every";
    if (fs.contains("filter")) {
      const double judged_by_filter = fs["filter"].value("judged", 0.0);
      shard.received_share = judged_by_filter > 0 ? 1.0 - fs["filter"].value("withheld", 0.0) / judged_by_filter : 1.0;
    }
    shards.push_back(shard);
  }
  FusionBenchmarkResult r = Combine(std::move(per_shard));
  r.vehicles = o.vehicles;
  if (o.shards > 1) {
    const ShardPrediction p = Predict(o, footprints, publishing.written, ShardPartitionOptions{}.super_tile_chunks);
    for (size_t i = 0; i < shards.size(); ++i) {
      shards[i].filtered_received_share = 1.0 - p.foreign_share[i];
      shards[i].filtered_foreign_share = p.filtered_foreign_share[i];
    }
    r.super_tile_study = nlohmann::json::array();
    for (int chunks : {8, 16, 32, 64}) {
      const ShardPrediction q = Predict(o, footprints, publishing.written, chunks);
      r.super_tile_study.push_back(
          {{"super_tile_chunks", chunks}, {"foreign_share", q.foreign_share}, {"straddling_share", q.straddling_share},
           {"band_area_share", q.band_area_share}});
    }
  }
  r.shards = std::move(shards);
  // The child is this binary on this CPU: it resolves "best" the same way.
  if (auto level = cpu::ParseSimdLevel(o.cpu_simd)) r.cpu_simd = std::string(cpu::SimdLevelName(cpu::ResolveSimdLevel(*level)));
  r.failures = std::move(publishing.failures);
  std::sort(r.failures.begin(), r.failures.end(),
            [](const FusionWriteFailure& a, const FusionWriteFailure& b) { return a.at_s < b.at_s; });
  return r;
}

namespace {
template <typename T>
T NumberAt(const nlohmann::json& j, const nlohmann::json::json_pointer& at) {
  return j.contains(at) && j.at(at).is_number() ? j.at(at).get<T>() : T{};
}
}  // namespace

FusionBenchmarkResult SummariseFusionRun(const FusionRunMeasurements& m, nlohmann::json fs) {
  using Ptr = nlohmann::json::json_pointer;
  if (!fs.is_object()) fs = nlohmann::json::object();
  FusionBenchmarkResult r;
  r.sensors = m.sensors;
  r.write_failures = m.write_failures;
  r.written = m.write_attempts - std::min(m.write_attempts, m.write_failures);
  // What was written, not what was due: a write that timed out offered nothing.
  r.offered_per_s = m.publishing_s > 0 ? static_cast<double>(r.written) / m.publishing_s : 0.0;
  r.fused_per_s = m.status_span_s > 0 ? static_cast<double>(m.status_fused) / m.status_span_s : 0.0;
  const uint64_t queue_drops = NumberAt<uint64_t>(fs, Ptr("/dropped"));
  r.dropped = queue_drops + r.write_failures;
  r.fused = NumberAt<uint64_t>(fs, Ptr("/fused"));
  r.rejected = NumberAt<uint64_t>(fs, Ptr("/rejected"));
  // Sharded, the models skipped as foreign are accounted for too (0 unsharded).
  r.in_flight_end = static_cast<int64_t>(r.written) - static_cast<int64_t>(r.fused) -
                    static_cast<int64_t>(queue_drops) - static_cast<int64_t>(r.rejected) -
                    static_cast<int64_t>(NumberAt<uint64_t>(fs, Ptr("/received_foreign")));
  r.latency_p50_ms = fs.contains(Ptr("/latency_ms/p50")) ? fs.at(Ptr("/latency_ms/p50")) : nlohmann::json(nullptr);
  r.latency_p99_ms = fs.contains(Ptr("/latency_ms/p99")) ? fs.at(Ptr("/latency_ms/p99")) : nlohmann::json(nullptr);
  r.cpu_percent = m.publishing_s > 0 ? 100.0 * m.fusion_cpu_s / m.publishing_s : 0.0;
  r.rss_mb = m.fusion_rss_mb;
  r.publishers_cpu_percent = m.publishing_s > 0 ? 100.0 * m.publishers_cpu_s / m.publishing_s : 0.0;
  r.fusion_lanes = NumberAt<int>(fs, Ptr("/lanes"));
  const double process_cpu_ms = NumberAt<double>(fs, Ptr("/threads_cpu_ms/process"));
  r.fusion_cpu_ms_per_model = r.fused > 0 ? process_cpu_ms / static_cast<double>(r.fused) : 0.0;
  r.warp_ms_median = NumberAt<double>(fs, Ptr("/warp_ms/p50"));
  r.stages = fs.contains("stages") ? fs["stages"] : nlohmann::json::object();
  r.threads_cpu_ms = fs.contains("threads_cpu_ms") ? fs["threads_cpu_ms"] : nlohmann::json::object();
  r.fusion_stats = std::move(fs);
  return r;
}

}  // namespace tessera
