#include "bench/FusionBenchmark.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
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

  void run(const FusionBenchmarkOptions& o, const std::vector<std::vector<msg::SensorModel>>& models,
           const std::vector<dds::DataWriter*>& writers, int64_t start_ns, int64_t end_ns) {
    const int64_t period_ns = static_cast<int64_t>(1e9 / o.rate_hz);
    std::vector<std::thread> threads;
    for (int i = 0; i < o.sensors; ++i) {
      threads.emplace_back([&, i] {
        const auto& mine = models[static_cast<size_t>(i % 4)];
        msg::SensorModel m;
        const std::string id = "bench-" + std::to_string(i);
        const int64_t phase = period_ns * i / o.sensors;
        for (int64_t k = 0;; ++k) {
          const int64_t t = start_ns + phase + k * period_ns;
          if (t >= end_ns) break;
          const int64_t wait = t - BenchWallClockNs();
          if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
          m = mine[static_cast<size_t>((k + i) % static_cast<int64_t>(mine.size()))];
          m.sensor_id(id);
          m.sequence_number(static_cast<uint64_t>(k + 1));
          m.stamp_ns(BenchWallClockNs());
          ++attempts;
          const int64_t write_ns = BenchWallClockNs();
          const ReturnCode_t rc = writers[static_cast<size_t>(i)]->write(&m, dds::HANDLE_NIL);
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

Expected<FusionBenchmarkResult> RunFusionBenchmark(const FusionBenchmarkOptions& o, const SpawnFusionProcess& spawn) {
  if (o.sensors < 1 || o.sensors > 1000) return MakeError(ErrorKind::kInvalidArgument, "--sensors must be in 1..1000");
  const int domain = o.resolvedDomain();
  const auto models = PrecomputeModels(o.ticks, o.rate_hz);
  for (const auto& m : models)
    if (m.empty()) return Environment("no simulated scan could be modelled");

  const std::filesystem::path stats = std::filesystem::temp_directory_path() /
                                      ("tessera-bench-fusion-" + std::to_string(getpid()) + ".json");
  std::vector<std::string> fusion_args = {"tessera", "fusion", "--domain", std::to_string(domain),
                                          "--backend", o.backend, "--overflow", o.overflow,
                                          "--lanes", std::to_string(o.lanes), "--cpu-simd", o.cpu_simd,
                                          "--status-hz", "4",
                                          "--stats-json", stats.string()};
  if (o.prefault_mb) fusion_args.insert(fusion_args.end(), {"--prefault-mb", std::to_string(*o.prefault_mb)});
  auto fusion_or = spawn(fusion_args);
  if (!fusion_or) return fusion_or.error();
  FusionProcess& fusion = **fusion_or;

  DdsOptions dopt;
  dopt.domain_id = domain;
  dopt.participant_name = "tessera-bench-fusion";
  auto ctx = DdsContext::Create(dopt);
  if (!ctx) return ctx.error();
  std::vector<dds::DataWriter*> writers;
  for (int i = 0; i < o.sensors; ++i) {
    auto w = (*ctx)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
    if (!w) return w.error();
    writers.push_back(*w);
  }
  auto status_reader = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_reader) return status_reader.error();
  for (dds::DataWriter* w : writers) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!WaitForMatch(w, 1, 0.25)) {
      if (fusion.poll()) return Environment("fusion exited with status " + std::to_string(fusion.exitStatus()));
      if (std::chrono::steady_clock::now() > deadline) return Environment("fusion did not match within 60 s");
    }
  }

  StatusSnapshot last;
  auto latest_status = [&]() {
    msg::FusionStatus st;
    dds::SampleInfo info;
    while (TakeNext(*status_reader, st, info) == TakeResult::kSample) last = {st.stamp_ns(), st.samples_fused()};
    return last;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // a status sample before the start
  const StatusSnapshot s0 = latest_status();
  const double cpu0 = CpuSeconds(fusion.pid()), self_cpu0 = CpuSeconds(getpid());
  const int64_t start_ns = BenchWallClockNs() + 100 * 1000 * 1000;
  const int64_t end_ns = start_ns + static_cast<int64_t>(o.duration_s * 1e9);
  Publishing publishing;
  publishing.run(o, models, writers, start_ns, end_ns);
  const double wall_s = static_cast<double>(BenchWallClockNs() - start_ns) * 1e-9;
  const double cpu1 = CpuSeconds(fusion.pid()), self_cpu1 = CpuSeconds(getpid());
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the status that covers the end
  const StatusSnapshot s1 = latest_status();
  const double rss_mb = PeakRssMb(fusion.pid());
  for (dds::DataWriter* w : writers) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  const int fusion_status = fusion.stop(30.0);

  std::ifstream stats_in(stats);
  nlohmann::json fs = nlohmann::json::parse(stats_in, nullptr, /*allow_exceptions=*/false);
  std::filesystem::remove(stats);
  if (fusion_status != 0 || !fs.is_object())
    return Environment("fusion exited with status " + std::to_string(fusion_status));
  FusionRunMeasurements m;
  m.sensors = o.sensors;
  m.write_attempts = publishing.attempts.load();
  m.write_failures = publishing.write_failures.load();
  m.publishing_s = wall_s;
  m.status_span_s = static_cast<double>(s1.stamp_ns - s0.stamp_ns) * 1e-9;
  m.status_fused = s1.fused - s0.fused;
  m.fusion_cpu_s = cpu1 - cpu0;
  m.publishers_cpu_s = self_cpu1 - self_cpu0;
  m.fusion_rss_mb = rss_mb;
  FusionBenchmarkResult r = SummariseFusionRun(m, std::move(fs));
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
  r.in_flight_end = static_cast<int64_t>(r.written) - static_cast<int64_t>(r.fused) -
                    static_cast<int64_t>(queue_drops) - static_cast<int64_t>(r.rejected);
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
