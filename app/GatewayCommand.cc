// `tessera gateway`: keeps the world map (gateway/WorldMap.h, a wavelet tree fed by
// tessera/map_update deltas), saves it (gateway/MapStore.h) and serves it over HTTP.
// docs/persistence.md: how the map is kept, saved, restored, and what a crash loses.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "GridPubSubTypes.h"
#include "MapUpdatePubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/ShutdownSignal.h"
#include "dds/GridCodec.h"
#include "dds/MapUpdateCodec.h"
#include "gateway/HttpServer.h"
#include "gateway/MapStore.h"
#include "gateway/WorldMap.h"

namespace tessera {

namespace {

struct GatewayCliOptions {
  DdsOptions dds;
  HttpServerOptions http;
  WorldMapOptions map;
  float max_abs_log_odds = 100.0f;  // tessera/grid values beyond this are rejected
  std::string map_file;             // empty: no persistence
  double save_period_s = 2.0;
  double max_map_file_mb = 1024.0;  // a larger file is refused on load
  std::string token_file;           // the bearer token (first line); required to bind beyond loopback
};

// The token comes from a file (or TESSERA_GATEWAY_TOKEN), not from the command
// line, where every local user could read it in the process list.
Expected<std::string> ReadTokenFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return MakeError(ErrorKind::kIo, "--token-file " + path + ": cannot be read");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ' || token.back() == '\t')) token.pop_back();
  if (token.size() < 16)
    return MakeError(ErrorKind::kInvalidArgument,
                     "--token-file " + path + ": the token (first line) must have at least 16 characters");
  return token;
}

// The fusion status and the gateway's DDS counters, as /api/status shows them (the
// keys tests and the viewer read: sensors, sensors_seen, samples_fused, ...).
struct FeedStatus {
  msg::FusionStatus fusion;
  uint64_t grid_chunks_received = 0, grid_chunks_rejected = 0, map_updates_received = 0, map_updates_rejected = 0;
  int64_t last_update_ns = 0;
  std::string last_error;

  nlohmann::json json() const {
    nlohmann::json sensors = nlohmann::json::array();
    for (const auto& s : fusion.sensors())
      sensors.push_back({{"sensor_id", s.sensor_id().to_string()},
                         {"samples_fused", s.samples_fused()},
                         {"last_sequence", s.last_sequence()},
                         {"last_stamp_ns", s.last_stamp_ns()},
                         // --- fusion at scale (issue 4): health and rates per sensor ---
                         {"stale", s.stale()},
                         {"alive", s.alive()},
                         {"received_per_s", s.received_per_s()},
                         {"fused_per_s", s.fused_per_s()},
                         {"samples_dropped", s.samples_dropped()},
                         {"queue_depth", s.queue_depth()},
                         {"overflow", s.overflow().to_string()}});
    return {{"sensors", sensors},
            {"sensors_seen", fusion.sensors().size()},
            {"sensors_stale", fusion.sensors_stale()},
            {"received_per_s", fusion.received_per_s()},
            {"fused_per_s", fusion.fused_per_s()},
            {"samples_dropped", fusion.samples_dropped()},
            {"latency_ms", {{"p50", fusion.latency_p50_ms()}, {"p99", fusion.latency_p99_ms()}}},
            // --- end fusion at scale ---
            {"samples_received", fusion.samples_received()},
            {"samples_fused", fusion.samples_fused()},
            {"samples_rejected", fusion.samples_rejected()},
            {"last_update_ns", last_update_ns},
            {"fusion_last_error", fusion.last_error().to_string()},
            {"errors",
             {{"grid_chunks_rejected", grid_chunks_rejected},
              {"map_updates_rejected", map_updates_rejected},
              {"last_error", last_error}}},
            {"grid_chunks_received", grid_chunks_received},
            {"map_updates_received", map_updates_received}};
  }
};

int64_t WallSeconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Loads the map file into `map` if there is one. A file that cannot be used is moved
// aside (PATH.corrupt-<time>) with a clear error and the gateway starts empty.
void LoadMapFile(const MapStore& store, WorldMap& map) {
  const char* role = "tessera gateway";
  nlohmann::json report = {{"path", store.path()}};
  auto refuse = [&](const Error& e) {
    std::fprintf(stderr, "%s: cannot use map file %s: %s\n", role, store.path().c_str(), e.ToString().c_str());
    report["result"] = "refused";
    report["error"] = e.ToString();
    if (auto aside = store.setAside(WallSeconds())) {
      report["set_aside_as"] = *aside;
      std::fprintf(stderr, "%s: kept it as %s; starting with an empty map\n", role, aside->c_str());
    } else {
      report["set_aside_error"] = aside.error().ToString();
    }
  };
  auto bytes = store.read();
  if (!bytes) {
    if (MapStore::NotFound(bytes.error())) {
      report["result"] = "absent";
    } else {
      refuse(bytes.error());
    }
    map.recordLoad(report);
    return;
  }
  auto contents = DecodeMapFile(*bytes);
  if (!contents) {
    refuse(contents.error());
    map.recordLoad(report);
    return;
  }
  const int64_t saved_ns = contents->saved_unix_ns;
  const size_t sessions = contents->sessions.size();
  if (auto st = map.restore(std::move(contents->map), contents->sessions, contents->bounds); !st) {
    refuse(st.error());
    map.recordLoad(report);
    return;
  }
  report["result"] = "loaded";
  report["bytes"] = bytes->size();
  report["saved_unix_ns"] = saved_ns;
  report["sessions"] = sessions;
  std::fprintf(stderr, "%s: loaded %s (%zu bytes, %zu sessions)\n", role, store.path().c_str(), bytes->size(),
               sessions);
  map.recordLoad(report);
}

void RunGateway(GatewayCliOptions o, ShutdownSignal& shutdown) {
  const char* role = "gateway";
  if (auto s = o.map.validate(); !s) Fail(role, s.error());
  if (!o.token_file.empty()) {
    auto token = ReadTokenFile(o.token_file);
    if (!token) Fail(role, token.error());
    o.http.bearer_token = *token;
  } else if (const char* env = std::getenv("TESSERA_GATEWAY_TOKEN"); env != nullptr && *env != '\0') {
    o.http.bearer_token = env;
  }
  if (!(o.save_period_s > 0.0)) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--save-period-s must be > 0"));
  MapUpdateLimits limits;
  limits.cell_m = o.map.cell_m;
  if (auto s = limits.validate(); !s) Fail(role, s.error());

  // The map first (from its file), then HTTP: the first tile served is the saved map.
  WorldMap map(o.map, SeedMode::kFromGrid);
  std::optional<MapStore> store;
  if (!o.map_file.empty()) {
    MapStoreOptions so;
    so.path = o.map_file;
    so.max_file_bytes = static_cast<uint64_t>(o.max_map_file_mb * 1024.0 * 1024.0);
    if (auto s = so.validate(); !s) Fail(role, s.error());
    // Saves would fail every period: say so now instead.
    const std::filesystem::path dir = std::filesystem::path(so.path).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      Fail(role, MakeError(ErrorKind::kIo, "--map-file: directory " + dir.string() + " does not exist"));
    store.emplace(so);
    LoadMapFile(*store, map);
  }
  const bool seeding = map.seeding();

  auto ctx = DdsContext::Create(o.dds);
  if (!ctx) Fail(role, ctx.error());
  auto update_reader = (*ctx)->createReader(TopicKind::kMapUpdate, dds::TypeSupport(new msg::MapUpdatePubSubType()));
  if (!update_reader) Fail(role, update_reader.error());
  auto status_reader = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_reader) Fail(role, status_reader.error());
  // tessera/grid only to seed an empty map (WorldMap.h): its transient-local chunks
  // are what fusion holds now, which tessera/map_update's history may not reach.
  dds::DataReader* grid_reader = nullptr;
  if (seeding) {
    auto r = (*ctx)->createReader(TopicKind::kGrid, dds::TypeSupport(new msg::GridChunkPubSubType()));
    if (!r) Fail(role, r.error());
    grid_reader = *r;
  }

  auto server = HttpServer::Start(o.http, map);
  if (!server) Fail(role, server.error());
  // The viewer URL on a line of its own: `tessera demo` and users read it.
  std::printf("http://%s:%d/\n", o.http.bind_address.c_str(), (*server)->port());
  std::fflush(stdout);

  std::optional<MapSaver> saver;
  if (store) saver.emplace(map, *store, o.save_period_s, map.version());

  dds::GuardCondition stop;
  shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
  dds::WaitSet waitset;
  std::vector<dds::DataReader*> readers = {*update_reader, *status_reader};
  if (grid_reader != nullptr) readers.push_back(grid_reader);
  for (dds::DataReader* r : readers) {
    r->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
    waitset.attach_condition(r->get_statuscondition());
  }
  waitset.attach_condition(stop);
  msg::MapUpdate update;
  msg::GridChunk chunk;
  msg::FusionStatus status;
  FeedStatus feed;
  dds::SampleInfo info;
  auto reject = [&](uint64_t& counter, const std::string& error) {
    ++counter;
    feed.last_error = error;
    map.reject(error);
    std::fprintf(stderr, "tessera gateway: rejected: %s\n", error.c_str());
  };
  while (!shutdown.requested()) {
    dds::ConditionSeq active;
    waitset.wait(active, eprosima::fastrtps::Duration_t(1, 0));
    bool changed = false;
    for (TakeResult t; (t = TakeNext(*update_reader, update, info)) != TakeResult::kNone;) {
      changed = true;
      ++feed.map_updates_received;
      if (t == TakeResult::kMalformed) {
        reject(feed.map_updates_rejected, "map update: payload could not be deserialized");
        continue;
      }
      auto u = DecodeMapUpdate(update, limits);
      if (!u) {
        reject(feed.map_updates_rejected, u.error().ToString());
        continue;
      }
      auto r = map.apply(*u);
      if (!r) {
        ++feed.map_updates_rejected;
        feed.last_error = r.error().ToString();
        std::fprintf(stderr, "tessera gateway: rejected: %s\n", feed.last_error.c_str());
      } else if (*r != ApplyOutcome::kDuplicate) {
        feed.last_update_ns = NowNs();
        if (*r == ApplyOutcome::kAppliedAfterGap)
          std::fprintf(stderr, "tessera gateway: map updates lost before sequence %llu\n",
                       static_cast<unsigned long long>(u->sequence));
      }
    }
    if (grid_reader != nullptr)
      for (TakeResult t; (t = TakeNext(grid_reader, chunk, info)) != TakeResult::kNone;) {
        changed = true;
        if (t == TakeResult::kMalformed) {
          reject(feed.grid_chunks_rejected, "grid chunk: payload could not be deserialized");
          continue;
        }
        auto d = DecodeGridChunk(chunk, o.map.cell_m, o.max_abs_log_odds);
        if (!d) {
          reject(feed.grid_chunks_rejected, d.error().ToString());
          continue;
        }
        ++feed.grid_chunks_received;
        if (map.seedChunk(d->key, d->revision, d->values->data())) feed.last_update_ns = NowNs();
      }
    for (TakeResult t; (t = TakeNext(*status_reader, status, info)) != TakeResult::kNone;)
      if (t == TakeResult::kSample) {
        feed.fusion = status;
        changed = true;
      }
    if (changed) map.setFusionStatus(feed.json());
  }
  std::fprintf(stderr, "tessera gateway: stopping\n");
  if (saver) {
    saver->stop();  // the last save
    const nlohmann::json s = map.status()["world_map"]["last_save"];
    if (!s.is_null() && !s["ok"].get<bool>())
      std::fprintf(stderr, "tessera gateway: the last save failed: %s\n", s["error"].get<std::string>().c_str());
  }
}

}  // namespace

void AddGatewayCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<GatewayCliOptions>();
  CLI::App* cmd = app.add_subcommand("gateway", "Serve the world map as tiles, status and a viewer over HTTP");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--port", o->http.port, "HTTP port (0: any free port)")->check(CLI::Range(0, 65535));
  cmd->add_option("--bind", o->http.bind_address, "address to listen on");
  cmd->add_option("--cell-m", o->map.cell_m, "grid cell size (m); must match fusion");
  cmd->add_option("--clamp", o->map.clamp_log_odds, "log-odds clamp |L| of the world map (fusion's: 7)")
      ->check(CLI::Range(0.1, 100.0));
  cmd->add_option("--map-file", o->map_file,
                  "save the world map here (atomically, every --save-period-s and at exit) and load it at start "
                  "(default: none, no persistence)");
  cmd->add_option("--save-period-s", o->save_period_s, "seconds between saves of a changed map (s)")
      ->check(CLI::Range(0.05, 3600.0));
  cmd->add_option("--max-map-file-mb", o->max_map_file_mb, "a map file larger than this is refused on load (MiB)")
      ->check(CLI::Range(1.0, 1e6));
  cmd->add_option("--token-file", o->token_file,
                  "bearer token file (first line, >= 16 characters; or TESSERA_GATEWAY_TOKEN): every request then "
                  "needs 'Authorization: Bearer TOKEN' or ?token=TOKEN; required with a non-loopback --bind");
  cmd->callback([o, &shutdown] { RunGateway(*o, shutdown); });
}

}  // namespace tessera
