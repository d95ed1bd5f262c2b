// `tessera bench fusion`: N simulated sensors publish through DDS to a real
// `tessera fusion` process (a child of this one) for a while; the result is what
// fusion took in, what it dropped, how long a model took from the sensor's write
// to the grid, and what the fusion process cost.
//
// The sensors are N DataWriters in threads of this process (one participant), not
// N processes: 100 processes on 2 cores would measure the scheduler more than
// fusion, and the DDS cost that matters (fusion's reader, deserialization, the
// loopback transport) is the same. Each sensor writes at its own phase (spread
// over the period, as unsynchronised sensors do) and drops a model whose write()
// times out, as a live sensor does. The models are precomputed SICK LMS-291 Dirac
// scans of the simulated car park (four corner mounts along the vehicle's loop),
// so the publishers cost little; sensor i uses corner i mod 4. Precomputing (and
// encoding) the samples once is legitimate: what is measured is fusion's side, and a
// real sensor builds its model on its own host. The bench's own CPU is reported as
// publishers_cpu_percent, so a reader can check it is not what limits the run.
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "SensorModelPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "app/ChildProcess.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "components/DiracModel.h"
#include "components/SimWorld.h"
#include "components/SimulatedLaser.h"
#include "components/VehiclePath.h"
#include "dds/KeyGuardedType.h"
#include "dds/DdsContext.h"
#include "dds/SensorModelCodec.h"

namespace tessera {

namespace {

struct BenchFusionOptions {
  int sensors = 4;
  double rate_hz = 10.0;
  double duration_s = 10.0;
  std::string backend = "sampling";
  // The benchmark's sensors are live (they drop a model whose write times out):
  // newest-wins measures the steady state; "auto" adds the switch-over transient.
  std::string overflow = "newest-wins";
  int lanes = 0;  // fusion's --lanes (0: its default, one per hardware thread)
  std::optional<int> prefault_mb;  // fusion's --prefault-mb (unset: its default)
  std::string json_path;
  int domain_id = 0;  // 0: 200 + pid % 30, apart from demos and tests
  int ticks = 50;     // distinct precomputed scans per corner (5 s of the loop at 10 Hz)
};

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

void RunBenchFusion(const BenchFusionOptions& o) {
  const char* role = "bench fusion";
  if (o.sensors < 1 || o.sensors > 1000) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--sensors must be in 1..1000"));
  const int domain = o.domain_id != 0 ? o.domain_id : 200 + static_cast<int>(getpid() % 30);
  std::fprintf(stderr, "tessera bench fusion: %d sensors x %.1f Hz for %.0f s, backend %s, domain %d\n", o.sensors,
               o.rate_hz, o.duration_s, o.backend.c_str(), domain);
  const auto models = PrecomputeModels(o.ticks, o.rate_hz);
  for (const auto& m : models)
    if (m.empty()) Fail(role, MakeError(ErrorKind::kEnvironment, "no simulated scan could be modelled"));

  const std::filesystem::path stats = std::filesystem::temp_directory_path() /
                                      ("tessera-bench-fusion-" + std::to_string(getpid()) + ".json");
  std::vector<std::string> fusion_args = {"tessera", "fusion", "--domain", std::to_string(domain),
                                          "--backend", o.backend, "--overflow", o.overflow,
                                          "--lanes", std::to_string(o.lanes), "--status-hz", "4",
                                          "--stats-json", stats.string()};
  if (o.prefault_mb) fusion_args.insert(fusion_args.end(), {"--prefault-mb", std::to_string(*o.prefault_mb)});
  auto fusion = ChildProcess::Spawn("fusion", fusion_args, ChildStdout::kInherit);
  if (!fusion) Fail(role, fusion.error());

  DdsOptions dopt;
  dopt.domain_id = domain;
  dopt.participant_name = "tessera-bench-fusion";
  auto ctx = DdsContext::Create(dopt);
  if (!ctx) Fail(role, ctx.error());
  std::vector<dds::DataWriter*> writers;
  for (int i = 0; i < o.sensors; ++i) {
    auto w = (*ctx)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
    if (!w) Fail(role, w.error());
    writers.push_back(*w);
  }
  auto status_reader = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_reader) Fail(role, status_reader.error());
  for (dds::DataWriter* w : writers) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!WaitForMatch(w, 1, 0.25)) {
      if (fusion->poll())
        Fail(role, MakeError(ErrorKind::kEnvironment, "fusion exited with status " + std::to_string(fusion->exitStatus())));
      if (std::chrono::steady_clock::now() > deadline)
        Fail(role, MakeError(ErrorKind::kEnvironment, "fusion did not match within 60 s"));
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
  const double cpu0 = CpuSeconds(fusion->pid()), self_cpu0 = CpuSeconds(getpid());
  const int64_t period_ns = static_cast<int64_t>(1e9 / o.rate_hz);
  const int64_t start_ns = NowNs() + 100 * 1000 * 1000;
  const int64_t end_ns = start_ns + static_cast<int64_t>(o.duration_s * 1e9);
  std::atomic<uint64_t> offered{0}, write_failures{0};
  struct WriteFailure {
    int sensor;
    double at_s;        // since the start of publishing
    double blocked_ms;  // how long write() took to fail
    uint32_t code;      // Fast DDS's ReturnCode_t (10: RETCODE_TIMEOUT)
  };
  constexpr uint64_t kFailuresListed = 20;
  std::mutex failures_mutex;
  std::vector<WriteFailure> failures;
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
        const int64_t wait = t - NowNs();
        if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
        m = mine[static_cast<size_t>((k + i) % static_cast<int64_t>(mine.size()))];
        m.sensor_id(id);
        m.sequence_number(static_cast<uint64_t>(k + 1));
        m.stamp_ns(NowNs());
        ++offered;
        const int64_t write_ns = NowNs();
        const ReturnCode_t rc = writers[static_cast<size_t>(i)]->write(&m, dds::HANDLE_NIL);
        if (rc != ReturnCode_t::RETCODE_OK) {
          // When, how long it blocked and why, for the summary: a write refused at
          // once is not the back-pressure that a 500 ms timeout is.
          const uint64_t n = write_failures++;
          if (n < kFailuresListed) {
            std::lock_guard<std::mutex> lock(failures_mutex);
            failures.push_back({i, static_cast<double>(write_ns - start_ns) * 1e-9,
                                static_cast<double>(NowNs() - write_ns) * 1e-6, rc()});
          }
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  const double wall_s = static_cast<double>(NowNs() - start_ns) * 1e-9;
  const double cpu1 = CpuSeconds(fusion->pid()), self_cpu1 = CpuSeconds(getpid());
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the status that covers the end
  const StatusSnapshot s1 = latest_status();
  const double rss_mb = PeakRssMb(fusion->pid());
  for (dds::DataWriter* w : writers) w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  const int fusion_status = fusion->stop(30.0);

  std::ifstream stats_in(stats);
  const nlohmann::json fs = nlohmann::json::parse(stats_in, nullptr, /*allow_exceptions=*/false);
  std::filesystem::remove(stats);
  if (fusion_status != 0 || !fs.is_object())
    Fail(role, MakeError(ErrorKind::kEnvironment, "fusion exited with status " + std::to_string(fusion_status)));
  const double status_span_s = static_cast<double>(s1.stamp_ns - s0.stamp_ns) * 1e-9;
  // ordered_json: the keys in the documented order.
  const nlohmann::ordered_json result = {
      {"sensors", o.sensors},
      {"offered_per_s", static_cast<double>(offered.load()) / o.duration_s},
      {"fused_per_s", status_span_s > 0 ? static_cast<double>(s1.fused - s0.fused) / status_span_s : 0.0},
      {"dropped", fs["dropped"].get<uint64_t>() + write_failures.load()},
      {"latency_ms", {{"p50", fs["latency_ms"]["p50"]}, {"p99", fs["latency_ms"]["p99"]}}},
      {"cpu_percent", 100.0 * (cpu1 - cpu0) / wall_s},
      {"rss_mb", rss_mb},
      // The simulated sensors (this process: N writers and their DDS threads), so a
      // reader can see that publishing is not what limits the measurement.
      {"publishers_cpu_percent", 100.0 * (self_cpu1 - self_cpu0) / wall_s},
      {"fusion_lanes", fs.value("lanes", 0)}};
  const double fused_total = fs.contains("fused") ? fs["fused"].get<double>() : 0.0;
  const double cells_total = fs.contains("cells_updated") ? fs["cells_updated"].get<double>() : 0.0;
  std::fprintf(stderr,
               "tessera bench fusion: %s (fusion: %s received, %s fused, %s queue drops, %.0f cells updated per fused "
               "model; %llu write timeouts)\n",
               result.dump().c_str(), fs["received"].dump().c_str(), fs["fused"].dump().c_str(),
               fs["dropped"].dump().c_str(), fused_total > 0 ? cells_total / fused_total : 0.0,
               static_cast<unsigned long long>(write_failures.load()));
  // Which seconds of fusion's run had a model over 50 ms (issue 4's p99 bound), from
  // the per-second worst latency in fusion's stats: a tail at the start is the cold
  // start (docs/fusion.md), one later is a stall.
  if (fs.contains("latency_max_ms_per_s") && fs["latency_max_ms_per_s"].is_array()) {
    std::string slow;
    const auto& per_s = fs["latency_max_ms_per_s"];
    for (size_t k = 0; k < per_s.size(); ++k)
      if (per_s[k].is_number() && per_s[k].get<double>() > 50.0)
        slow += " " + std::to_string(k) + " (" + std::to_string(static_cast<int>(per_s[k].get<double>())) + " ms)";
    std::fprintf(stderr, "tessera bench fusion: seconds of the run with a model over 50 ms:%s\n",
                 slow.empty() ? " none" : slow.c_str());
  }
  std::sort(failures.begin(), failures.end(), [](const WriteFailure& a, const WriteFailure& b) { return a.at_s < b.at_s; });
  for (const WriteFailure& f : failures)
    std::fprintf(stderr, "tessera bench fusion: write failed: sensor %d at %.3f s after %.1f ms, return code %u\n",
                 f.sensor, f.at_s, f.blocked_ms, f.code);
  if (!o.json_path.empty()) std::ofstream(o.json_path) << result.dump(2) << "\n";
  std::printf("%s\n", result.dump().c_str());
}

}  // namespace

void AddBenchFusionCommand(CLI::App& bench) {
  auto o = std::make_shared<BenchFusionOptions>();
  CLI::App* cmd = bench.add_subcommand("fusion", "N simulated sensors through DDS into a real fusion process");
  cmd->add_option("--sensors", o->sensors, "number of simulated sensors (DataWriters)")->check(CLI::Range(1, 1000));
  cmd->add_option("--rate", o->rate_hz, "scans per second per sensor (Hz)")->check(CLI::Range(0.1, 1000.0));
  cmd->add_option("--duration", o->duration_s, "seconds of publishing")->check(CLI::Range(1.0, 3600.0));
  cmd->add_option("--backend", o->backend, "fusion's warp backend (tessera fusion --backend)");
  cmd->add_option("--overflow", o->overflow, "fusion's overflow policy (tessera fusion --overflow)");
  cmd->add_option("--prefault-mb", o->prefault_mb, "fusion's heap prefault (tessera fusion --prefault-mb; MB)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--lanes", o->lanes, "samples fusion warps at once (tessera fusion --lanes; 0: its default)")
      ->check(CLI::Range(0, 64));
  cmd->add_option("--domain", o->domain_id, "DDS domain (default: 200 + pid % 30)")->check(CLI::Range(0, 232));
  cmd->add_option("--json", o->json_path, "write the result here");
  cmd->callback([o] { RunBenchFusion(*o); });
}

}  // namespace tessera
