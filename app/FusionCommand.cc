// `tessera fusion`: subscribes to every sensor's models, fuses them into the world
// grid and publishes the changed chunks and a status sample.
#include <cstdio>
#include <memory>

#include "GridPubSubTypes.h"
#include "SensorModelPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/ShutdownSignal.h"
#include "dds/GridCodec.h"
#include "dds/SensorModelCodec.h"
#include "fusion/GridFuser.h"
#include "fusion/SamplingWarp.h"

namespace tessera {

namespace {

struct FusionCliOptions {
  DdsOptions dds;
  GridFuserOptions fuser;
  double publish_hz = 4.0;
  double status_hz = 1.0;
};

void RunFusion(const FusionCliOptions& o, ShutdownSignal& shutdown) {
  const char* role = "fusion";
  if (auto s = o.fuser.validate(); !s) Fail(role, s.error());
  auto ctx = DdsContext::Create(o.dds);
  if (!ctx) Fail(role, ctx.error());
  auto reader = (*ctx)->createReader(TopicKind::kSensorModel, dds::TypeSupport(new msg::SensorModelPubSubType()));
  if (!reader) Fail(role, reader.error());
  auto grid_writer = (*ctx)->createWriter(TopicKind::kGrid, dds::TypeSupport(new msg::GridChunkPubSubType()));
  if (!grid_writer) Fail(role, grid_writer.error());
  auto status_writer = (*ctx)->createWriter(TopicKind::kFusionStatus, dds::TypeSupport(new msg::FusionStatusPubSubType()));
  if (!status_writer) Fail(role, status_writer.error());

  GridFuser fuser(o.fuser, std::make_unique<SamplingWarp>());
  dds::GuardCondition stop;
  shutdown.onShutdown([&stop] { stop.set_trigger_value(true); });
  dds::WaitSet waitset;
  (*reader)->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  waitset.attach_condition((*reader)->get_statuscondition());
  waitset.attach_condition(stop);

  uint64_t received = 0, chunks_published = 0, revision = 0, rejected_on_decode = 0;
  std::string last_error;
  const int64_t publish_period_ns = static_cast<int64_t>(1e9 / o.publish_hz);
  const int64_t status_period_ns = static_cast<int64_t>(1e9 / o.status_hz);
  int64_t next_publish = MonotonicNs() + publish_period_ns, next_status = MonotonicNs();
  std::fprintf(stderr, "tessera fusion: domain %d, cell %.3f m, clamp ±%.1f, backend %s\n", o.dds.domain_id,
               o.fuser.cell_m, o.fuser.clamp_log_odds, "sampling");

  msg::SensorModel in;
  msg::GridChunk chunk_msg;
  msg::FusionStatus status_msg;
  status_msg.fusion_id("fusion");
  while (!shutdown.requested()) {
    const int64_t now = MonotonicNs();
    const int64_t wait_ns = std::max<int64_t>(0, std::min(next_publish, next_status) - now);
    dds::ConditionSeq active;
    waitset.wait(active, eprosima::fastrtps::Duration_t(static_cast<int32_t>(wait_ns / 1000000000),
                                                        static_cast<uint32_t>(wait_ns % 1000000000)));
    dds::SampleInfo info;
    // Bounded: under load, publication and shutdown still get their turn.
    while (MonotonicNs() < next_publish && !shutdown.requested()) {
      const TakeResult took = TakeNext(*reader, in, info);
      if (took == TakeResult::kNone) break;
      ++received;
      if (took == TakeResult::kMalformed) {
        ++rejected_on_decode;
        last_error = "sensor model sample: payload could not be deserialized";
        std::fprintf(stderr, "tessera fusion: rejected sample: %s\n", last_error.c_str());
        continue;
      }
      auto sample = DecodeSensorModel(in);
      if (!sample) {  // malformed on the wire: never reaches the grid
        ++rejected_on_decode;
        last_error = sample.error().ToString();
        std::fprintf(stderr, "tessera fusion: rejected sample: %s\n", last_error.c_str());
        continue;
      }
      if (Status st = fuser.fuse(*sample); !st) {
        last_error = st.error().ToString();
        std::fprintf(stderr, "tessera fusion: rejected sample: %s\n", last_error.c_str());
      }
    }
    const int64_t t = MonotonicNs();
    if (t >= next_publish) {
      next_publish = t + publish_period_ns;
      const int64_t stamp = NowNs();
      for (const ChunkKey& key : fuser.grid().takeDirty()) {
        EncodeGridChunk(key, *fuser.grid().findChunk(key), fuser.grid().cellSize(), ++revision, stamp, chunk_msg);
        if ((*grid_writer)->write(&chunk_msg)) ++chunks_published;
      }
    }
    if (t >= next_status) {
      next_status = t + status_period_ns;
      status_msg.stamp_ns(NowNs());
      status_msg.samples_received(received);
      status_msg.samples_fused(fuser.counters().fused);
      status_msg.samples_rejected(fuser.counters().rejected + rejected_on_decode);
      status_msg.chunks_published(chunks_published);
      status_msg.last_error(last_error.substr(0, 255));
      status_msg.sensors().clear();
      for (const auto& [id, c] : fuser.sensors()) {
        msg::SensorStat s;
        s.sensor_id(id.substr(0, 64));
        s.samples_fused(c.fused);
        s.last_sequence(c.last_sequence);
        s.last_stamp_ns(c.last_stamp_ns);
        s.last_received_ns(0);
        status_msg.sensors().push_back(s);
      }
      (*status_writer)->write(&status_msg);
    }
  }
  std::fprintf(stderr, "tessera fusion: stopping (received %llu, fused %llu, rejected %llu)\n",
               static_cast<unsigned long long>(received), static_cast<unsigned long long>(fuser.counters().fused),
               static_cast<unsigned long long>(fuser.counters().rejected + rejected_on_decode));
}

}  // namespace

void AddFusionCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<FusionCliOptions>();
  CLI::App* cmd = app.add_subcommand("fusion", "Fuse every sensor's models into the world grid");
  AddDdsOptions(*cmd, o->dds);
  cmd->add_option("--cell-m", o->fuser.cell_m, "grid cell size (m)");
  cmd->add_option("--clamp", o->fuser.clamp_log_odds, "log-odds clamp |L| (paper 002: 7)");
  cmd->add_option("--publish-hz", o->publish_hz, "rate of grid chunk publication (Hz)")->check(CLI::Range(0.1, 100.0));
  cmd->callback([o, &shutdown] { RunFusion(*o, shutdown); });
}

}  // namespace tessera
