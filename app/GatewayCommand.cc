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
#include "app/OptionChecks.h"
#include "app/ShutdownSignal.h"
#include "core/LogEscape.h"
#include "gateway/HttpServer.h"
#include "gateway/MapFeed.h"
#include "gateway/MapStore.h"
#include "gateway/WorldMap.h"
#include "wavelet/WaveletMap.h"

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

int64_t WallSeconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Loads the map file into `map` if there is one (gateway/MapStore.h LoadMapFile) and
// says what happened: a file that cannot be used is moved aside and the map starts
// empty. One that cannot be moved aside is an error: the gateway does not start,
// since its first save would replace the file (docs/persistence.md).
Status LoadAndReport(MapStore& store, WorldMap& map) {
  const char* role = "tessera gateway";
  const nlohmann::json r = LoadMapFile(store, map, WallSeconds());
  const std::string result = r.value("result", "");
  if (r.value("left_in_place", false))
    return MakeError(ErrorKind::kIo, "cannot use map file " + store.path() + ": " + r.value("error", "") +
                                         "; could not set it aside: " + r.value("set_aside_error", "") +
                                         "; not starting, so that no save replaces it (move it away, or give "
                                         "--map-file a regular file in a writable directory, and start again)");
  if (result == "refused") {
    std::fprintf(stderr, "%s: cannot use map file %s: %s\n", role, store.path().c_str(),
                 r.value("error", "").c_str());
    std::fprintf(stderr, "%s: kept it as %s; starting with an empty map\n", role,
                 r.value("set_aside_as", "").c_str());
  } else if (result == "loaded") {
    std::fprintf(stderr, "%s: loaded %s (%zu bytes, %zu sessions)\n", role, store.path().c_str(),
                 r["bytes"].get<size_t>(), r["sessions"].get<size_t>());
    if (r.value("saved_in_future", false))
      std::fprintf(stderr, "%s: note: %s says it was saved after now (saved_unix_ns %lld); check this host's clock\n",
                   role, store.path().c_str(), static_cast<long long>(r["saved_unix_ns"].get<int64_t>()));
  }
  return OkStatus();
}

void RunGateway(GatewayCliOptions o, ShutdownSignal& shutdown) {
  const char* role = "gateway";
  // Every options struct before anything is built from it: their constructors
  // TESSERA_CHECK what validate() refuses.
  if (auto s = o.map.validate(); !s) Fail(role, s.error());
  if (auto s = WaveletMapOptions{o.map.cell_m}.validate(); !s) Fail(role, s.error());
  if (!o.token_file.empty()) {
    auto token = ReadTokenFile(o.token_file);
    if (!token) Fail(role, token.error());
    o.http.bearer_token = *token;
  } else if (const char* env = std::getenv("TESSERA_GATEWAY_TOKEN"); env != nullptr && *env != '\0') {
    o.http.bearer_token = env;
  }
  if (!(o.save_period_s > 0.0)) Fail(role, MakeError(ErrorKind::kInvalidArgument, "--save-period-s must be > 0"));
  // The HTTP options too, before the map file is loaded and DDS joined: a refusal
  // comes at once, in the command's own words where it has them.
  if (o.http.bearer_token.empty() && !IsLoopbackAddress(o.http.bind_address))
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "--bind " + o.http.bind_address +
                             " is not loopback: serving the map beyond this host needs --token-file (or "
                             "TESSERA_GATEWAY_TOKEN)"));
  if (auto s = o.http.validate(); !s) Fail(role, s.error());
  MapFeedOptions feed_options;
  feed_options.cell_m = o.map.cell_m;
  feed_options.max_abs_log_odds = o.max_abs_log_odds;
  if (auto s = feed_options.validate(); !s) Fail(role, s.error());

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
    if (auto s = LoadAndReport(*store, map); !s) Fail(role, s.error());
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
  const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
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
  MapFeed feed(map, feed_options);
  dds::SampleInfo info;
  // What fusion sent, quoted in the error (sensor ids, frame ids), escaped: one line each.
  auto log_rejected = [](const Error& e) {
    std::fprintf(stderr, "tessera gateway: rejected: %s\n", EscapeForLog(e.ToString()).c_str());
  };
  while (!shutdown.requested()) {
    dds::ConditionSeq active;
    waitset.wait(active, eprosima::fastrtps::Duration_t(1, 0));
    // Statuses first: a shard's status names its session before its deltas are
    // applied, so the map takes a concurrent shard for one (WorldMap.h, Seeding); a
    // delta that still comes first waits for it in the feed (MapFeed::onMapUpdate).
    for (TakeResult t; (t = TakeNext(*status_reader, status, info)) != TakeResult::kNone;) {
      if (t == TakeResult::kMalformed) {
        log_rejected(feed.onMalformed(FeedTopic::kFusionStatus));
      } else {
        feed.onFusionStatus(status);
      }
    }
    for (TakeResult t; (t = TakeNext(*update_reader, update, info)) != TakeResult::kNone;) {
      if (t == TakeResult::kMalformed) {
        log_rejected(feed.onMalformed(FeedTopic::kMapUpdate));
        continue;
      }
      auto r = feed.onMapUpdate(update);
      if (!r) {
        log_rejected(r.error());
      } else if (*r == ApplyOutcome::kAppliedAfterGap) {
        std::fprintf(stderr, "tessera gateway: map updates lost before sequence %llu\n",
                     static_cast<unsigned long long>(update.sequence_number()));
      }
    }
    if (grid_reader != nullptr)
      for (TakeResult t; (t = TakeNext(grid_reader, chunk, info)) != TakeResult::kNone;) {
        if (t == TakeResult::kMalformed) {
          log_rejected(feed.onMalformed(FeedTopic::kGrid));
        } else if (auto r = feed.onGridChunk(chunk); !r) {
          log_rejected(r.error());
        }
      }
    // Also when nothing came (at least once a second): each fusion's status age and
    // liveness move on.
    feed.publishStatus();
  }
  feed.releaseAllHeld();
  std::fprintf(stderr, "tessera gateway: stopping\n");
  if (saver) {
    saver->stop();  // the last save
    const nlohmann::json s = map.status()["map"]["last_save"];
    if (!s.is_null() && !s["ok"].get<bool>())
      std::fprintf(stderr, "tessera gateway: the last save failed: %s\n", s["error"].get<std::string>().c_str());
  }
}

}  // namespace

void AddGatewayCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<GatewayCliOptions>();
  CLI::App* cmd = app.add_subcommand("gateway", "Serve the world map as tiles, status and a viewer over HTTP");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--port", o->http.port, "HTTP port (0: any free port)")->check(FiniteIn(0, 65535));
  cmd->add_option("--bind", o->http.bind_address, "address to listen on");
  // fusion's bounds (GridFuserOptions), within the wavelet map's.
  cmd->add_option("--cell-m", o->map.cell_m, "grid cell size (m); must match fusion")->check(FiniteIn(0.001, 10.0));
  cmd->add_option("--clamp", o->map.clamp_log_odds, "log-odds clamp |L| of the world map (fusion's: 7)")
      ->check(FiniteIn(0.1, 100.0));
  cmd->add_option("--map-file", o->map_file,
                  "save the world map here (atomically, every --save-period-s and at exit) and load it at start "
                  "(default: none, no persistence)");
  cmd->add_option("--save-period-s", o->save_period_s, "seconds between saves of a changed map (s)")
      ->check(FiniteIn(0.05, 3600.0));
  cmd->add_option("--max-map-file-mb", o->max_map_file_mb, "a map file larger than this is refused on load (MiB)")
      ->check(FiniteIn(1.0, 1e6));
  cmd->add_option("--token-file", o->token_file,
                  "bearer token file (first line, >= 16 characters; or TESSERA_GATEWAY_TOKEN): every request then "
                  "needs 'Authorization: Bearer TOKEN' or ?token=TOKEN; required with a non-loopback --bind (default: none)");
  cmd->callback([o, &shutdown] { RunGateway(*o, shutdown); });
}

}  // namespace tessera
