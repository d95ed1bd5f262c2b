// `tessera fusion`: subscribes to every sensor's models, fuses them into the world
// grid and publishes the changed chunks (tessera/grid, and their deltas on
// tessera/map_update for the gateway's world map), the rolling window around the
// vehicle for ROS 2 tools (rt/map, rt/map_updates), and its health
// (tessera/fusion_status, tessera/sensor_status). docs/fusion.md describes the
// service. Options here; the service is fusion/FusionService.h, its DDS adapter
// dds/FusionNode.h.
#include <cstdio>
#include <memory>
#include <string>

#include "app/CliHelp.h"
#include "app/Commands.h"
#include "app/DdsCli.h"
#include "app/HeapPrefault.h"
#include "app/OptionChecks.h"
#include "app/ShutdownSignal.h"
#include "dds/FusionNode.h"
#include "dds/ShardModelFilter.h"
#include "fusion/FusionLanes.h"
#include "fusion/FusionService.h"
#include "fusion/FusionStats.h"
#include "fusion/GlWarp.h"
#include "fusion/ShardPartition.h"
#include "fusion/WarpBackendFactory.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

namespace {

// --shard-delivery: which models DDS brings a shard (dds/ShardModelFilter.h).
enum class ShardDelivery { kFiltered, kEvery };

struct FusionCliOptions {
  FusionNodeOptions node;
  FusionServiceOptions service;
  std::string backend = "cpu";  // its accuracy and cost against exact: docs/warp.md
  int lanes = 0;                // samples decoded and warped at once; 0: one per hardware thread (gl: 1)
  std::string cpu_simd = "best";  // the cpu backend's row kernels (fusion/cpu/SimdLevel.h)
  GlFilter gl_filter = GlFilter::kBox;  // the gl backend's filter (fusion/GlWarp.h)
  // gl: where the grid of the region being observed lives (fusion/GridFuser.h).
  GridResidence gl_grid = GridResidence::kBackend;
  bool gl_grid_given = false;
  GlBatchKernel gl_batch_kernel = GlBatchKernel::kAuto;  // gl: a batch clamped after every model (fusion/GlWarp.h)
  bool gl_batch_kernel_given = false;   // --gl-grid on the command line: refused without a gl backend
  std::string stats_json;       // written at exit (the benchmark reads it)
  // Heap faulted in at start (app/HeapPrefault.h), sized to fusion's anonymous
  // memory at many sensors (docs/fusion.md, "Heap prefault"). 0: none, malloc as glibc sets it.
  int prefault_mb = 64;
  ShardDelivery shard_delivery = ShardDelivery::kFiltered;
};

// The service's ModelDelivery for the options: filtered only where there are shards.
FusionServiceOptions ServiceOptionsOf(const FusionCliOptions& o) {
  FusionServiceOptions s = o.service;
  const bool sharded = s.fuser.shard && s.fuser.shard->shard_count > 1;
  s.delivery = sharded && o.shard_delivery == ShardDelivery::kFiltered ? ModelDelivery::kShardFiltered
                                                                       : ModelDelivery::kEvery;
  return s;
}

void RunFusion(const FusionCliOptions& o, ShutdownSignal& shutdown) {
  const char* role = "fusion";
  // Every option before any start-up work: a refused one costs no prefault and
  // starts no thread.
  FusionServiceOptions service = ServiceOptionsOf(o);
  auto kind = ParseWarpBackendKind(o.backend);
  if (!kind) Fail(role, kind.error());
  if (o.gl_filter == GlFilter::kTexture) {
    if (*kind != WarpBackendKind::kGl)
      Fail(role, MakeError(ErrorKind::kInvalidArgument, "--gl-filter texture: needs --backend gl (it is the gl backend's filter)"));
    kind = WarpBackendKind::kGlTexture;
  }
  if (o.gl_grid_given && !IsGlBackend(*kind))
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "--gl-grid: needs --backend gl (it says where the gl backend keeps the grid)"));
  if (o.gl_batch_kernel_given && !IsGlBackend(*kind))
    Fail(role, MakeError(ErrorKind::kInvalidArgument,
                         "--gl-batch-kernel: needs --backend gl (it says how the gl backend draws a batch)"));
  WarpBackendSettings settings;
  // The safety radius's worst case is the host's (fusion/GridFuser.h): every model
  // would go to the host, so the grid stays there.
  if (IsGlBackend(*kind) && o.gl_grid == GridResidence::kBackend && service.fuser.safety_radius_m > 0.0)
    std::fprintf(stderr, "tessera fusion: --safety-radius-m is worked out on the host: the grid stays there "
                         "(as --gl-grid host)\n");
  else if (IsGlBackend(*kind) && o.gl_grid == GridResidence::kBackend) {
    service.fuser.residence = GridResidence::kBackend;
    settings.gl_grid_clamp = GlGridClamp::kPerModel;
    settings.gl_clamp_log_odds = service.fuser.clamp_log_odds;
    settings.gl_batch_kernel = o.gl_batch_kernel;
  }
  if (auto s = service.validate(); !s) Fail(role, s.error());
  settings.cpu_simd = *cpu::ParseSimdLevel(o.cpu_simd);  // checked by the option's choices
  if (*kind == WarpBackendKind::kCpu && !cpu::SimdLevelSupported(settings.cpu_simd))
    Fail(role, MakeError(ErrorKind::kInvalidArgument, "--cpu-simd: this CPU does not run " + o.cpu_simd));
  // Then the prefault, before the DDS and lane threads exist (they would get malloc
  // arenas of their own, not faulted in). Only latency depends on it: where malloc is
  // not glibc's (ASan's allocator refuses mallopt) fusion says so and goes on without.
  if (auto prefault = PrefaultHeap(static_cast<size_t>(o.prefault_mb) << 20); !prefault)
    std::fprintf(stderr, "tessera fusion: no heap prefault: %s\n", prefault.error().ToString().c_str());
  else if (prefault->bytes > 0)
    std::fprintf(stderr, "tessera fusion: heap prefault: %zu MB in %.2f s (%ld page faults)\n", prefault->bytes >> 20,
                 prefault->seconds, prefault->minor_faults);
  auto lanes = MakeFusionLanes(*kind, o.lanes, settings);
  if (!lanes) Fail(role, lanes.error());
  if (*kind == WarpBackendKind::kCpu)
    std::fprintf(stderr, "tessera fusion: cpu warp on %zu lanes, row kernels %s\n", lanes->size(),
                 std::string(cpu::SimdLevelName(cpu::ResolveSimdLevel(settings.cpu_simd))).c_str());
  if (IsGlBackend(*kind))
    std::fprintf(stderr, "tessera fusion: %s; %s\n", lanes->front()->description().c_str(),
                 service.fuser.residence == GridResidence::kBackend
                     ? "the grid around the sensors kept there (models added in batches, changed chunks read back)"
                     : "each model read back and added on the host");
  if (const auto& shard = service.fuser.shard; shard && shard->shard_count > 1)
    std::fprintf(stderr,
                 "tessera fusion: shard %d of %d (super-tiles of %d chunks): writes only its own chunks; models "
                 "delivered: %s\n",
                 shard->shard_index, shard->shard_count, shard->super_tile_chunks,
                 service.delivery == ModelDelivery::kShardFiltered ? "only those that can touch them (DDS content filter)"
                                                                   : "every model");
  auto node = FusionNode::Create(o.node, service, std::move(*lanes));
  if (!node) Fail(role, node.error());
  FusionNode& n = **node;
  {
    const ShutdownSignal::Registration on_shutdown = shutdown.onShutdown([&n] { n.requestStop(); });
    n.run([&shutdown] { return shutdown.requested(); });
  }
  FusionStats stats = n.service().stats();
  const ShardFilterCounters filter = ShardModelFilterFactory::Instance().counters();
  stats.filter_judged = filter.evaluated;
  stats.filter_withheld = filter.withheld;
  WriteFusionStatsJson(stats, o.stats_json);
  if (service.delivery == ModelDelivery::kShardFiltered)
    std::fprintf(stderr, "tessera fusion: shard filter: %llu models judged, %llu withheld (they could not touch this shard)\n",
                 static_cast<unsigned long long>(filter.evaluated), static_cast<unsigned long long>(filter.withheld));
  std::fprintf(stderr, "tessera fusion: stopping (received %llu, fused %llu, rejected %llu, dropped %llu)\n",
               static_cast<unsigned long long>(stats.received), static_cast<unsigned long long>(stats.fused),
               static_cast<unsigned long long>(stats.rejected), static_cast<unsigned long long>(stats.dropped));
}

}  // namespace

void AddFusionCommand(CLI::App& app, ShutdownSignal& shutdown) {
  auto o = std::make_shared<FusionCliOptions>();
  FusionServiceOptions& s = o->service;
  CLI::App* cmd = app.add_subcommand("fusion", "Fuse every sensor's models into the world grid");
  AddDdsOptions(*cmd, o->node.dds);
  // The ranges are the options structs' (validate()); FusionServiceOptions::validate()
  // checks what spans several options (the window against the cell size).
  cmd->add_option("--cell-m", s.fuser.cell_m, "grid cell size (m)")->check(FiniteIn(0.001, 10.0));
  cmd->add_option("--clamp", s.fuser.clamp_log_odds, "log-odds clamp |L| (paper 002: 7)")
      ->check(FiniteIn(0.1, 100.0));
  cmd->add_option("--safety-radius-m", s.fuser.safety_radius_m,
                  "cells this close to a sensor take the worst-case occupancy (m; 0: off)")
      ->check(FiniteIn(0.0, 100.0));
  AddChoiceOption(*cmd, "--backend", o->backend, {"exact", "sampling", "line", "cpu", "gl"},
                  "warp backend: exact (the map overlay), sampling, line, cpu or gl (docs/warp.md)");
  AddChoiceOption(*cmd, "--gl-filter", o->gl_filter,
                  Choices<GlFilter>{{"box", GlFilter::kBox}, {"texture", GlFilter::kTexture}},
                  "with --backend gl: box (each cell's footprint integrated, as the cpu backend) or texture (the "
                  "paper's trilinear mipmapped texture mapping, anisotropic where the GPU has it; docs/gpu.md)");
  CLI::Option* gl_grid = AddChoiceOption(*cmd, "--gl-grid", o->gl_grid,
                  Choices<GridResidence>{{"gpu", GridResidence::kBackend}, {"host", GridResidence::kHost}},
                  "with --backend gl: gpu (the grid around the sensors kept on the GPU, models added there in "
                  "batches, the changed chunks read back) or host (each model warped on the GPU, read back and "
                  "added on the host; docs/gpu.md)");
  CLI::Option* gl_batch_kernel = AddChoiceOption(*cmd, "--gl-batch-kernel", o->gl_batch_kernel,
                  Choices<GlBatchKernel>{{"auto", GlBatchKernel::kAuto},
                                         {"fragment", GlBatchKernel::kFragment},
                                         {"compute", GlBatchKernel::kCompute}},
                  "with --backend gl and the grid on the GPU: fragment (three draws a model), compute (one dispatch "
                  "a batch, GL 4.3) or auto (compute on a GPU, fragment on Mesa's software renderer)");
  cmd->add_option("--max-batch", s.max_batch,
                  "models fused per drain of the queues (with --backend gl: one GPU submission); each holds a "
                  "decoded dense model in memory (MBs)")
      ->check(FiniteIn(1, 64));
  cmd->add_option("--lanes", o->lanes,
                  "samples decoded and warped at once, one per thread (0: one per hardware thread; gl: always 1)")
      ->check(FiniteIn(0, 64));
  AddChoiceOption(*cmd, "--cpu-simd", o->cpu_simd, {"best", "sse2", "avx2", "avx512"},
                  "instruction set of the cpu backend's row kernels (best: the widest this CPU runs)");
  cmd->add_option("--publish-hz", s.publish_hz, "rate of grid chunk and rt/map_updates publication (Hz)")
      ->check(FiniteIn(0.1, 100.0));
  cmd->add_option("--map-hz", s.map_hz, "rate of full rt/map publication (Hz)")->check(FiniteIn(0.01, 100.0));
  cmd->add_option("--status-hz", s.status_hz, "rate of fusion and sensor status publication (Hz)")
      ->check(FiniteIn(0.1, 100.0));
  cmd->add_option("--queue", s.queues.capacity_per_sensor, "samples queued in fusion per back-pressure sensor")
      ->check(FiniteIn(1, 4096));
  cmd->add_option("--queue-newest-wins", s.queues.newest_wins_capacity,
                  "samples queued in fusion per newest-wins sensor (older ones are dropped; at most --queue)")
      ->check(FiniteIn(1, 4096));
  AddChoiceOption(*cmd, "--overflow", s.overflow,
                  Choices<OverflowMode>{{"auto", OverflowMode::kAuto},
                                        {"newest-wins", OverflowMode::kNewestWins},
                                        {"back-pressure", OverflowMode::kBackPressure}},
                  "auto (lossless until a sensor drops models itself, then newest-wins), newest-wins or back-pressure");
  cmd->add_option("--stale-after-s", s.health.silence_stale_s, "a sensor silent this long is stale (s)")
      ->check(FiniteIn(0.0, 86400.0, IntervalEnds::kOpenLow));
  // At most 65536 cells of the largest cell size; validate() holds them to 65536 cells.
  cmd->add_option("--window-m", s.window.width_m, "rolling window width along x (m)")
      ->check(FiniteIn(0.001, 655360.0));
  cmd->add_option("--window-height-m", s.window.height_m, "rolling window height along y (m)")
      ->check(FiniteIn(0.001, 655360.0));
  cmd->add_option("--window-step-cells", s.window.shift_step_cells, "the window moves in steps of this many cells")
      ->check(FiniteIn(1, 65536));
  cmd->add_option("--follow", s.follow_sensor, "the window follows this sensor's vehicle pose (default: any, newest)");
  cmd->add_option("--evict-radius-m", s.evict_radius_m,
                  "published chunks farther than this from every vehicle heard leave fusion's memory (m; 0: never)")
      ->check(FiniteIn(0.0, 1e6));
  cmd->add_option("--evict-idle-s", s.evict_anchor_idle_s,
                  "a sensor silent for longer than this no longer keeps the chunks near its vehicle in memory (s)")
      ->check(FiniteIn(1e-3, 1e6));
  // Checked as it is read, so a bad value is refused, naming --shard, before any start-up work.
  cmd->add_option_function<std::string>(
         "--shard",
         [o](const std::string& text) {
           const ShardPartitionOptions shard = *ParseShardPartition(text);
           o->service.fuser.shard = shard;
           // tessera/fusion_status is keyed by fusion_id: each shard's status is an
           // instance of its own, so a reader keeping the last per instance has all.
           if (shard.shard_count > 1)
             o->service.fusion_id =
                 "fusion-" + std::to_string(shard.shard_index) + "-of-" + std::to_string(shard.shard_count);
         },
         "fuse only shard I of N of the world's chunks (I/N, 0 <= I < N <= 256): the other shards' chunks are "
         "never written, and models that touch none of this shard's are skipped before the warp (default: off)")
      ->check(CLI::Validator(
          [](std::string& text) {
            auto shard = ParseShardPartition(text);
            return shard ? std::string() : shard.error().message;
          },
          "I/N"));
  AddChoiceOption(*cmd, "--shard-delivery", o->shard_delivery,
                  Choices<ShardDelivery>{{"filtered", ShardDelivery::kFiltered}, {"every", ShardDelivery::kEvery}},
                  "with --shard: filtered (each sensor's writer sends the shard only the models that can touch its "
                  "chunks) or every (every model, the foreign ones skipped here)");
  cmd->add_option("--map-frame", o->node.map_frame, "frame_id of rt/map");
  cmd->add_option("--prefault-mb", o->prefault_mb,
                  "heap faulted in at start, so the first samples do not pay first-touch page faults (MB; 0: none)")
      ->check(FiniteIn(0, 1024));
  cmd->add_option("--stats-json", o->stats_json, "write counters and latency percentiles here at exit (default: none)");
  cmd->callback([o, gl_grid, gl_batch_kernel, &shutdown] {
    o->gl_grid_given = gl_grid->count() > 0;
    o->gl_batch_kernel_given = gl_batch_kernel->count() > 0;
    RunFusion(*o, shutdown);
  });
}

}  // namespace tessera
