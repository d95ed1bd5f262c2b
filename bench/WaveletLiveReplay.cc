#include "bench/WaveletLiveReplay.h"

#include <chrono>
#include <cmath>
#include <utility>

#include "GridPubSubTypes.h"
#include "MapUpdatePubSubTypes.h"
#include "components/LaserModelBuilder.h"
#include "components/LaserPipeline.h"
#include "components/SensorModelSink.h"
#include "dds/FusionWireDecoder.h"
#include "dds/GridCodec.h"
#include "dds/MapUpdateCodec.h"
#include "dds/SensorModelCodec.h"
#include "fusion/FusionLanes.h"
#include "gateway/MapFeed.h"

namespace tessera {

namespace {

using Clock = std::chrono::steady_clock;
double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

constexpr const char* kSensorId = "laser";

}  // namespace

Status WaveletLiveOptions::validate() const {
  if (!(replay_hz >= 0.0) || !std::isfinite(replay_hz))
    return MakeError(ErrorKind::kInvalidArgument, "replay_hz must be finite and >= 0");
  FusionServiceOptions f = fusion;
  f.fuser.cell_m = cell_m;
  return f.validate();
}

struct WaveletLiveReplay::Impl final : SensorModelSink, FusionSink {
  explicit Impl(const WaveletLiveOptions& o)
      : replay_hz(o.replay_hz),
        world(WorldMapOptions{o.cell_m}, SeedMode::kFromGrid),
        feed(world, MapFeedOptions{o.cell_m}),
        decoder(FusionService::kDefaultMaxBatch),
        published_grid(o.cell_m) {}

  // --- The laser process's writer (SensorModelPublisher without the DataWriter) ---
  Status publish(SensorModelSample s) override {
    s.sensor_id = kSensorId;
    s.sequence = ++sequence;
    s.stamp_ns = now_ns;  // stamped at publication: the log's clock here
    msg::SensorModel m;
    if (auto st = EncodeSensorModel(s, SensorModelCodecOptions{}, m); !st) return st;
    // FusionModelReader's hand-over, received at once.
    service->accept(kSensorId, s.sequence, WriterKey{1}, std::make_unique<FusionWireModel>(std::move(m)), now_ns,
                    now_ns);
    ++written;
    return OkStatus();
  }
  void sleepUntil(std::chrono::steady_clock::time_point) override {}
  uint64_t published() const override { return written; }
  uint64_t writeFailures() const override { return 0; }

  // --- Fusion's publications (FusionPublisher's encoding, held for the gateway) ---
  bool publishChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision,
                    int64_t stamp_ns) override {
    grid_out.emplace_back();
    EncodeGridChunk(key, chunk, cell_m, revision, stamp_ns, grid_out.back());
    // Cells fusion no longer knows (an evicted chunk seen again) keep their last value.
    WorldGrid::Chunk& last = published_grid.chunk(key);
    for (size_t i = 0; i < chunk.size(); ++i)
      if (!std::isnan(chunk[i])) last[i] = chunk[i];
    return true;
  }
  void retireChunk(ChunkKey key) override {
    ++evicted;
    evicted_keys.insert(key);
  }
  MapUpdateWrite publishMapUpdate(const MapUpdate& update) override {
    updates_out.emplace_back();
    EncodeMapUpdate(update, updates_out.back());
    return {0, true};
  }
  bool publishWindow(const std::vector<int8_t>&, const RollingWindow&, int64_t, int64_t) override { return true; }
  bool publishWindowUpdate(const std::vector<int8_t>&, const RasterRect&, int64_t) override { return true; }
  void publishSensorStatus(const std::string&, int64_t, const SensorStatReport&) override {}
  void publishFusionStatus(const FusionStatusReport&) override {}
  void note(const std::string&) override {}

  // One wake of the gateway's loop: the map updates, then the grid chunks.
  Status deliver() {
    for (const msg::MapUpdate& u : updates_out)
      if (auto r = feed.onMapUpdate(u); !r) return r.error();
    for (const msg::GridChunk& c : grid_out)
      if (auto r = feed.onGridChunk(c); !r) return r.error();
    updates_out.clear();
    grid_out.clear();
    return OkStatus();
  }

  // After fusion's step at now_ns: times it and the gateway's apply.
  Status step(Clock::time_point fuse_start, bool at_end) {
    if (at_end) service->finish();
    else service->publishDue(now_ns);
    const auto t1 = Clock::now();
    pending.fuse_ms += MsBetween(fuse_start, t1);
    if (updates_out.empty() && grid_out.empty()) return OkStatus();  // nothing was due
    if (auto s = deliver(); !s) return s;
    pending.apply_ms = MsBetween(t1, Clock::now());
    publications.push_back(pending);
    pending = {};
    return OkStatus();
  }

  const double replay_hz;
  WorldMap world;
  MapFeed feed;
  FusionWireDecoder decoder;
  std::unique_ptr<FusionService> service;
  std::unique_ptr<LaserPipeline> pipeline;
  WorldGrid published_grid;
  std::vector<msg::GridChunk> grid_out;
  std::vector<msg::MapUpdate> updates_out;
  std::vector<WaveletLivePublication> publications;
  WaveletLivePublication pending;
  int64_t now_ns = 0;
  bool started = false;
  uint64_t sequence = 0, written = 0, evicted = 0;
  std::unordered_set<ChunkKey, ChunkKeyHash> evicted_keys;
};

WaveletLiveReplay::WaveletLiveReplay(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WaveletLiveReplay::~WaveletLiveReplay() = default;

Expected<std::unique_ptr<WaveletLiveReplay>> WaveletLiveReplay::Create(const WaveletLiveOptions& options) {
  if (auto s = options.validate(); !s) return s.error();
  FusionServiceOptions fo = options.fusion;
  fo.fuser.cell_m = options.cell_m;
  auto lanes = MakeFusionLanes(WarpBackendKind::kCpu, 1);
  if (!lanes) return lanes.error();
  auto builder = LaserModelBuilder::Create(LaserModelOptions{});
  if (!builder) return builder.error();
  auto impl = std::make_unique<Impl>(options);
  Impl& i = *impl;
  FusionClock clock{[&i] { return i.now_ns; }, [&i] { return i.now_ns; }};
  i.service = std::make_unique<FusionService>(fo, std::move(*lanes), i.decoder, i, clock);
  i.pipeline = std::make_unique<LaserPipeline>(kSensorId, std::move(*builder), i);
  return std::unique_ptr<WaveletLiveReplay>(new WaveletLiveReplay(std::move(impl)));
}

Status WaveletLiveReplay::addScan(const LaserScan& scan) {
  Impl& i = *impl_;
  const double t_s = i.replay_hz > 0.0 ? static_cast<double>(i.sequence) / i.replay_hz : scan.stamp_s;
  i.now_ns = static_cast<int64_t>(std::llround(t_s * 1e9));
  if (!i.started) {
    i.service->start(i.now_ns);
    i.started = true;
  }
  const auto t0 = Clock::now();
  i.pipeline->publish(scan);
  while (i.service->fuseBatch() > 0) {
  }
  ++i.pending.scans;
  return i.step(t0, false);
}

Status WaveletLiveReplay::finish() {
  Impl& i = *impl_;
  if (!i.started) return OkStatus();
  return i.step(Clock::now(), true);
}

const WorldMap& WaveletLiveReplay::worldMap() const { return impl_->world; }
const WorldGrid& WaveletLiveReplay::fusionGrid() const { return impl_->service->fuser().grid(); }
const WorldGrid& WaveletLiveReplay::publishedGrid() const { return impl_->published_grid; }
const std::vector<WaveletLivePublication>& WaveletLiveReplay::publications() const { return impl_->publications; }
uint64_t WaveletLiveReplay::scansFused() const { return impl_->service->fuser().counters().fused; }
uint64_t WaveletLiveReplay::scansRejected() const {
  return impl_->pipeline->counters().scans_rejected + impl_->service->fuser().counters().rejected;
}
uint64_t WaveletLiveReplay::chunksEvicted() const { return impl_->evicted; }
bool WaveletLiveReplay::everEvicted(ChunkKey key) const { return impl_->evicted_keys.count(key) != 0; }

}  // namespace tessera
