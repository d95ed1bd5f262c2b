// `tessera demo`: a full deployment on loopback, every role its own OS process.
// Default: the simulated car park with four SICK LMS-291, one per corner of the
// car (the GPU paper's experiment). --log replays a real CARMEN log instead.
// --shards N runs fusion as N processes, `tessera fusion --shard I/N`.
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include "app/ChildProcess.h"
#include "app/Commands.h"
#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "app/ShutdownSignal.h"

namespace tessera {

namespace {

enum class ReplayMode { kFast, kRecorded };

struct DemoOptions {
  int port = 8080;
  std::string log_path;
  double duration_s = 0.0;  // 0: until Ctrl-C / SIGTERM
  int domain_id = 0;
  double sim_rate_hz = 10.0;
  ReplayMode replay = ReplayMode::kFast;
  // A fast replay's cap, passed to the laser: a viewer can follow the robot at this
  // rate, where uncapped the whole log is in in seconds (LMS-291: at most 75 Hz).
  double replay_max_hz = 40.0;
  std::string transport = "udp";
  std::string depth_path;  // TUM RGB-D folder: adds a depth sensor process
  std::string profile_file;  // Fast DDS profile file, passed to every child
  std::string profile_name;
  std::string map_file;  // the gateway's --map-file (docs/persistence.md); empty: none
  std::optional<double> no_return_at_or_above_m;  // passed to the log laser; unset: detected
  int shards = 1;  // fusion processes; 1: one unsharded fusion
  std::string backend = "cpu";  // fusion's --backend
};

enum class Role { kSensor, kFusion, kGateway };

// A Fast DDS profile for a sharded demo: the transport the demo's children build
// without a profile (dds/DdsContext.cc: UDPv4 only with 4 MiB socket buffers, or
// Fast DDS's builtins for shm), and a participant lease of 2 s instead of Fast DDS's
// 20 s. A stopped shard's reader stays matched at every sensor until its lease
// expires, and each sensor's reliable KEEP_ALL writer, its history full, blocks every
// write meanwhile, the live shards' too (docs/fusion.md, "Sharded fusion"); on one
// host, where no network outage needs riding out, the others fuse again within about
// 2 s rather than 20.
std::string ShortLeaseProfileXml(const std::string& transport) {
  const bool udp = transport == "udp";
  std::string xml =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\"><profiles>\n";
  if (udp)
    xml +=
        "  <transport_descriptors><transport_descriptor>\n"
        "    <transport_id>tessera_demo_udp</transport_id><type>UDPv4</type>\n"
        "    <sendBufferSize>4194304</sendBufferSize><receiveBufferSize>4194304</receiveBufferSize>\n"
        "  </transport_descriptor></transport_descriptors>\n";
  xml += "  <participant profile_name=\"tessera-demo-shards\" is_default_profile=\"true\"><rtps>\n";
  if (udp)
    xml +=
        "    <useBuiltinTransports>false</useBuiltinTransports>\n"
        "    <userTransports><transport_id>tessera_demo_udp</transport_id></userTransports>\n";
  xml +=
      "    <sendSocketBufferSize>4194304</sendSocketBufferSize>\n"
      "    <listenSocketBufferSize>4194304</listenSocketBufferSize>\n"
      "    <builtin><discovery_config>\n"
      "      <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>\n"
      "      <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>\n"
      "    </discovery_config></builtin>\n"
      "  </rtps></participant>\n"
      "</profiles></dds>\n";
  return xml;
}

// A file in the temporary folder, removed when this goes out of scope.
class TempFile {
 public:
  // Empty path() when the file could not be written.
  TempFile(const std::string& stem, const std::string& suffix, const std::string& text) {
    std::error_code ec;
    const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
    if (ec) return;
    std::string pattern = (dir / (stem + "-XXXXXX" + suffix)).string();
    const int fd = ::mkstemps(pattern.data(), static_cast<int>(suffix.size()));
    if (fd < 0) return;
    const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    if (::close(fd) == 0 && written) path_ = pattern;
    else ::unlink(pattern.c_str());
  }
  ~TempFile() {
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Reads one line from fd within timeout_s; empty on timeout or EOF.
std::string ReadLine(int fd, double timeout_s) {
  std::string line;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    char c;
    if (read(fd, &c, 1) != 1) break;
    if (c == '\n') return line;
    line += c;
  }
  return {};
}

void RunDemo(const DemoOptions& o, ShutdownSignal& shutdown) {
  if (o.no_return_at_or_above_m &&
      (!std::isfinite(*o.no_return_at_or_above_m) || !(*o.no_return_at_or_above_m > 0.0) || o.log_path.empty())) {
    std::fprintf(stderr, "tessera demo: --no-return-at-or-above-m must be a finite number > 0 (m), with --log\n");
    throw CLI::RuntimeError(2);
  }
  if (o.shards < 1 || o.shards > 16) {
    std::fprintf(stderr, "tessera demo: --shards must be an integer in 1..16 (fusion processes), not %d\n", o.shards);
    throw CLI::RuntimeError(2);
  }
  const std::string domain = std::to_string(o.domain_id);
  // Declared before the children, so that it outlives them (they read it at start).
  std::unique_ptr<TempFile> lease_profile;
  std::vector<std::unique_ptr<ChildProcess>> children;
  std::vector<Role> roles;  // of children[i]
  auto spawn = [&](const std::string& name, Role role, std::vector<std::string> args,
                   ChildStdout out) -> ChildProcess* {
    args.insert(args.begin(), "tessera");
    auto c = ChildProcess::Spawn(name, args, out);
    if (!c) {
      std::fprintf(stderr, "tessera demo: cannot start %s: %s\n", name.c_str(), c.error().ToString().c_str());
      throw CLI::RuntimeError(2);
    }
    children.push_back(std::make_unique<ChildProcess>(std::move(*c)));
    roles.push_back(role);
    return children.back().get();
  };
  std::vector<std::string> dds = {"--domain", domain, "--transport", o.transport};
  if (!o.profile_file.empty()) dds.insert(dds.end(), {"--profile", o.profile_file});
  if (!o.profile_name.empty()) dds.insert(dds.end(), {"--profile-name", o.profile_name});
  // Sharded, without a profile of the user's: the short lease (ShortLeaseProfileXml).
  // A profile given (also through FASTRTPS_DEFAULT_PROFILES_FILE) is used as it is.
  if (o.shards > 1 && o.profile_file.empty() && o.profile_name.empty() &&
      std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE") == nullptr) {
    lease_profile = std::make_unique<TempFile>("tessera-demo-lease", ".xml", ShortLeaseProfileXml(o.transport));
    if (lease_profile->path().empty()) {
      std::fprintf(stderr, "tessera demo: cannot write the short-lease DDS profile in the temporary folder\n");
      throw CLI::RuntimeError(2);
    }
    dds.insert(dds.end(), {"--profile", lease_profile->path()});
  }
  auto with = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  if (o.shards == 1) {
    spawn("fusion", Role::kFusion, with({"fusion", "--backend", o.backend}, dds), ChildStdout::kInherit);
  } else {
    for (int i = 0; i < o.shards; ++i) {
      const std::string shard = std::to_string(i) + "/" + std::to_string(o.shards);
      spawn("fusion " + shard, Role::kFusion, with({"fusion", "--backend", o.backend, "--shard", shard}, dds),
            ChildStdout::kInherit);
    }
  }
  std::vector<std::string> gateway_args = {"gateway", "--port", std::to_string(o.port)};
  if (!o.map_file.empty()) gateway_args.insert(gateway_args.end(), {"--map-file", o.map_file});
  ChildProcess* gateway = spawn("gateway", Role::kGateway, with(gateway_args, dds), ChildStdout::kPipe);
  const std::string url = ReadLine(gateway->stdoutFd(), 10.0);
  if (url.empty()) {
    std::fprintf(stderr, "tessera demo: the gateway did not start (port %d in use?)\n", o.port);
    throw CLI::RuntimeError(2);
  }
  // Every shard matched before a sensor's first reading: a shard that matches later
  // never gets the readings written before it.
  std::vector<std::string> sensor_dds = dds;
  if (o.shards > 1) sensor_dds.insert(sensor_dds.end(), {"--wait-match-count", std::to_string(o.shards)});
  if (o.log_path.empty()) {
    const char* names[4] = {"front-left", "rear-left", "rear-right", "front-right"};
    const std::string epoch = std::to_string(NowNs());  // one vehicle clock for all four sensors
    for (int i = 0; i < 4; ++i)
      spawn(std::string("laser ") + names[i], Role::kSensor,
            with({"laser", "--source", "sim", "--corner", std::to_string(i), "--sensor-id", std::string("sick-") + names[i],
                  "--epoch-ns", epoch, "--rate-hz", std::to_string(o.sim_rate_hz)},
                 sensor_dds),
            ChildStdout::kInherit);
  } else {
    std::vector<std::string> laser_args = {"laser", "--source", "log", "--log", o.log_path, "--sensor-id", "log-laser",
                                           "--replay", o.replay == ReplayMode::kFast ? "fast" : "recorded"};
    if (o.replay == ReplayMode::kFast) {
      char hz[32];
      std::snprintf(hz, sizeof hz, "%.17g", o.replay_max_hz);
      laser_args.insert(laser_args.end(), {"--replay-max-hz", hz});
    }
    if (o.no_return_at_or_above_m) {
      char metres[32];
      std::snprintf(metres, sizeof metres, "%.17g", *o.no_return_at_or_above_m);
      laser_args.insert(laser_args.end(), {"--no-return-at-or-above-m", metres});
    }
    spawn("laser log", Role::kSensor, with(laser_args, sensor_dds), ChildStdout::kInherit);
  }
  if (!o.depth_path.empty())
    spawn("depth kinect", Role::kSensor,
          with({"depth", "--source", "tum", "--path", o.depth_path, "--sensor-id", "kinect", "--replay", "recorded",
                "--loop"},
               sensor_dds),
          ChildStdout::kInherit);
  std::printf("%s\n", url.c_str());
  std::fflush(stdout);
  if (o.shards > 1)
    std::fprintf(stderr, "tessera demo: fusion in %d shards (tessera fusion --shard I/%d)%s\n", o.shards, o.shards,
                 lease_profile ? ", every process with a 2 s DDS participant lease" : "");
  std::fprintf(stderr, "tessera demo: %zu processes running on domain %d; Ctrl-C stops them\n", children.size(),
               o.domain_id);

  const auto start = std::chrono::steady_clock::now();
  std::vector<bool> reported(children.size(), false);
  while (!shutdown.requested()) {
    if (o.duration_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= o.duration_s)
      break;
    for (size_t i = 0; i < children.size(); ++i) {
      if (!reported[i] && children[i]->poll()) {
        reported[i] = true;
        std::fprintf(stderr, "tessera demo: %s exited with status %d\n", children[i]->name().c_str(),
                     children[i]->exitStatus());
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // Sensors first, so fusion publishes their last models; the gateway last. The
  // processes of one role stop in parallel.
  int worst = 0;
  for (const Role role : {Role::kSensor, Role::kFusion, Role::kGateway}) {
    for (size_t i = 0; i < children.size(); ++i)
      if (roles[i] == role) children[i]->terminate();
    for (size_t i = 0; i < children.size(); ++i)
      if (roles[i] == role) worst = std::max(worst, children[i]->waitOrKill(5.0));
  }
  std::fprintf(stderr, "tessera demo: stopped (%s)\n", worst == 0 ? "all processes exited cleanly" : "some process failed");
  if (worst != 0) throw CLI::RuntimeError(1);
}

}  // namespace

void AddDemoCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Run a full deployment on this host (simulated sensors by default)");
  cmd->add_option("--port", o->port, "gateway HTTP port")->check(FiniteIn(1, 65535));
  cmd->add_option("--log", o->log_path,
                  "replay this CARMEN log (.log or .log.gz) instead of the simulator (default: none, the simulator)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--duration", o->duration_s, "stop after this many seconds (s; 0: run until Ctrl-C)")
      ->check(FiniteIn(0.0, 1e7));
  cmd->add_option("--domain", o->domain_id, "DDS domain id")->check(FiniteIn(0, 232));
  cmd->add_option("--rate-hz", o->sim_rate_hz, "scan rate of each simulated sensor (Hz)")->check(FiniteIn(0.1, 75.0));
  AddChoiceOption(*cmd, "--replay", o->replay,
                  Choices<ReplayMode>{{"fast", ReplayMode::kFast}, {"recorded", ReplayMode::kRecorded}},
                  "log replay: fast (as fast as fusion takes it) or recorded (recorded rate)");
  cmd->add_option("--replay-max-hz", o->replay_max_hz,
                  "with --log and a fast replay: the laser's --replay-max-hz (Hz; 0: no cap; still lossless)")
      ->check(FiniteIn(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--depth", o->depth_path,
                  "also run a depth sensor replaying this TUM RGB-D folder in a loop, e.g. "
                  "../shared/data/tum-rgbd-fr1-rpy (default: none)")
      ->check(CLI::ExistingDirectory);
  AddChoiceOption(*cmd, "--transport", o->transport, {"udp", "shm"}, "DDS transport of every process: udp or shm");
  cmd->add_option("--profile", o->profile_file,
                  "Fast DDS XML profile file for every process (deploy/profiles/) (default: none)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--profile-name", o->profile_name, "participant profile in that file (default: its default one)");
  cmd->add_option("--no-return-at-or-above-m", o->no_return_at_or_above_m,
                  "with --log: the laser's --no-return-at-or-above-m (m, finite, > 0): readings at or above it "
                  "are no return (default: known and detected codes)")
      ->check(FiniteIn(0.0, 1e4, IntervalEnds::kOpenLow));
  cmd->add_option("--map-file", o->map_file,
                  "the gateway keeps the world map in this file: loaded at start, saved every 2 s and at exit "
                  "(default: none, no persistence)");
  cmd->add_option("--shards", o->shards,
                  "fusion processes: tessera fusion --shard I/N for I in 0..N-1, each owning part of the world "
                  "(docs/fusion.md, \"Sharded fusion\"); with more than one and no --profile, every process gets "
                  "a 2 s DDS participant lease")
      ->check(FiniteIn(1, 16))
      ->capture_default_str();
  AddChoiceOption(*cmd, "--backend", o->backend, {"cpu", "gl"},
                  "fusion's warp backend: cpu, or gl (on the GPU through EGL, the grid around the sensors kept "
                  "there; docs/gpu.md)");
  cmd->callback([o, &shutdown] { RunDemo(*o, shutdown); });
}

}  // namespace tessera
