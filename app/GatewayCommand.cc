// `tessera gateway`: keeps the world map from tessera/grid and serves it over HTTP.
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>

#include "GridPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/ShutdownSignal.h"
#include "dds/GridCodec.h"
#include "gateway/HttpServer.h"
#include "gateway/MapSource.h"

namespace tessera {

namespace {

struct GatewayCliOptions {
  DdsOptions dds;
  HttpServerOptions http;
  double cell_m = 0.05;
  float max_abs_log_odds = 100.0f;
};

// The gateway's map: written by the DDS loop, read by the HTTP threads.
class GatewayMap final : public MapSource {
 public:
  explicit GatewayMap(double cell_m) : grid_(cell_m) {}
  void withGrid(const std::function<void(const WorldGrid&)>& f) const override {
    std::lock_guard<std::mutex> lock(mu_);
    f(grid_);
  }
  nlohmann::json status() const override {
    std::lock_guard<std::mutex> lock(mu_);
    nlohmann::json sensors = nlohmann::json::array();
    for (const auto& s : fusion_.sensors())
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
            {"sensors_seen", fusion_.sensors().size()},
            {"sensors_stale", fusion_.sensors_stale()},
            {"received_per_s", fusion_.received_per_s()},
            {"fused_per_s", fusion_.fused_per_s()},
            {"samples_dropped", fusion_.samples_dropped()},
            {"latency_ms", {{"p50", fusion_.latency_p50_ms()}, {"p99", fusion_.latency_p99_ms()}}},
            // --- end fusion at scale ---
            {"samples_received", fusion_.samples_received()},
            {"samples_fused", fusion_.samples_fused()},
            {"samples_rejected", fusion_.samples_rejected()},
            {"last_update_ns", last_update_ns_},
            {"fusion_last_error", fusion_.last_error().to_string()},
            {"errors", {{"grid_chunks_rejected", chunks_rejected_}, {"last_error", last_error_}}},
            {"grid_chunks_received", chunks_received_}};
  }
  void apply(const msg::GridChunk& m, float max_abs) {
    std::lock_guard<std::mutex> lock(mu_);
    auto d = DecodeGridChunk(m, grid_.cellSize(), max_abs);
    if (!d) {
      ++chunks_rejected_;
      last_error_ = d.error().ToString();
      std::fprintf(stderr, "tessera gateway: rejected chunk: %s\n", last_error_.c_str());
      return;
    }
    grid_.setChunk(d->key, d->values->data());
    ++chunks_received_;
    last_update_ns_ = NowNs();
  }
  void countMalformed() {
    std::lock_guard<std::mutex> lock(mu_);
    ++chunks_rejected_;
    last_error_ = "grid chunk: payload could not be deserialized";
  }
  void setFusionStatus(const msg::FusionStatus& s) {
    std::lock_guard<std::mutex> lock(mu_);
    fusion_ = s;
  }

 private:
  mutable std::mutex mu_;
  WorldGrid grid_;
  msg::FusionStatus fusion_;
  uint64_t chunks_received_ = 0, chunks_rejected_ = 0;
  int64_t last_update_ns_ = 0;
  std::string last_error_;
};

void RunGateway(const GatewayCliOptions& o, ShutdownSignal& shutdown) {
  const char* role = "gateway";
  auto ctx = DdsContext::Create(o.dds);
  if (!ctx) Fail(role, ctx.error());
  auto grid_reader = (*ctx)->createReader(TopicKind::kGrid, dds::TypeSupport(new msg::GridChunkPubSubType()));
  if (!grid_reader) Fail(role, grid_reader.error());
  auto status_reader = (*ctx)->createReader(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_reader) Fail(role, status_reader.error());

  GatewayMap map(o.cell_m);
  auto server = HttpServer::Start(o.http, map);
  if (!server) Fail(role, server.error());
  // The viewer URL on a line of its own: `tessera demo` and users read it.
  std::printf("http://%s:%d/\n", o.http.bind_address.c_str(), (*server)->port());
  std::fflush(stdout);

  dds::GuardCondition stop;
  shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
  dds::WaitSet waitset;
  for (dds::DataReader* r : {*grid_reader, *status_reader}) {
    r->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
    waitset.attach_condition(r->get_statuscondition());
  }
  waitset.attach_condition(stop);
  msg::GridChunk chunk;
  msg::FusionStatus status;
  while (!shutdown.requested()) {
    dds::ConditionSeq active;
    waitset.wait(active, eprosima::fastrtps::Duration_t(1, 0));
    dds::SampleInfo info;
    for (TakeResult t; (t = TakeNext(*grid_reader, chunk, info)) != TakeResult::kNone;) {
      if (t == TakeResult::kSample) map.apply(chunk, o.max_abs_log_odds);
      else map.countMalformed();
    }
    for (TakeResult t; (t = TakeNext(*status_reader, status, info)) != TakeResult::kNone;)
      if (t == TakeResult::kSample) map.setFusionStatus(status);
  }
  std::fprintf(stderr, "tessera gateway: stopping\n");
}

}  // namespace

void AddGatewayCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<GatewayCliOptions>();
  CLI::App* cmd = app.add_subcommand("gateway", "Serve the world map as tiles, status and a viewer over HTTP");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--port", o->http.port, "HTTP port (0: any free port)")->check(CLI::Range(0, 65535));
  cmd->add_option("--bind", o->http.bind_address, "address to listen on");
  cmd->add_option("--cell-m", o->cell_m, "grid cell size (m); must match fusion");
  cmd->callback([o, &shutdown] { RunGateway(*o, shutdown); });
}

}  // namespace tessera
