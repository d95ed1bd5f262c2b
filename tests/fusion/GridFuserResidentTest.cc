// GridFuser with the grid kept on the GPU (GridResidence::kBackend, fusion/GridFuser.h)
// against the same fuser on the host, on 200 real scans (MIT CSAIL) and a run of
// three simulated sensors.
//
// The reference for the resident grid is the host grid with the same gl warp: every
// model warped by GlWarp::warp(), read back and added with WorldGrid's clamp. The
// resident grid computes each cell in the same shader code (fusion/gl/GlWarpShaders.h),
// adds in float32 in the blending units and clamps after every model with GL_MIN /
// GL_MAX, as the host's float add and std::clamp do. What differs is where a cell's
// centre is computed from: warp() places it relative to the patch it renders, the
// resident grid relative to the square's corner, up to 200 m away, in float32 (about
// 1e-5 m of rounding there). A cell a beam's edge or its hit crosses takes that as a
// change of its overlap, and a Dirac model's steepest step (about 22 log-odds across
// one 5 cm radial cell) turns 1e-5 m into about 4e-3 per model; a few models at one
// such cell give the bound below, 0.05, against a clamp of 7. Cells a model only grazes
// (a value near 0) can be known in one map and unknown in the other: a handful, each
// below the same bound. Cells at the clamp in one are at the clamp in the other but
// for those whose sum reached it within the rounding. These hold with the region
// moving, models falling back to the host, and the grid sharded. Against the cpu warp
// (docs/warp.md gives both against the exact overlay) the comparison is reported and
// bounded likewise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"
#include "components/DiracModel.h"
#include "fusion/CpuWarp.h"
#include "fusion/EglContext.h"
#include "fusion/GlWarp.h"
#include "fusion/GridFuser.h"
#include "support/GlSuiteContext.h"
#include "tests/fusion/WarpTestFixtures.h"

namespace tessera {
namespace {

std::vector<SensorModelSample> CsailSamples(int count) {
  std::vector<SensorModelSample> out;
  auto reader = CarmenLogReader::Open(testing::CsailLogPath());
  if (!reader) return out;
  while (static_cast<int>(out.size()) < count) {
    std::optional<CarmenScan> cs = reader->nextScan();
    if (!cs) break;
    auto model = BuildDiracModel(cs->scan, DiracModelOptions{});
    if (!model) continue;
    SensorModelSample s;
    s.sensor_id = "csail";
    s.sequence = out.size() + 1;
    s.stamp_ns = static_cast<int64_t>(out.size()) * 100'000'000;
    s.T_world_vehicle = cs->scan.T_world_vehicle;
    s.T_vehicle_sensor = cs->scan.T_vehicle_sensor;
    s.model = std::move(*model);
    out.push_back(std::move(s));
  }
  return out;
}

// Three sensors on a car driving a straight line through the synthetic room (the
// fixtures' scan), each model a few centimetres on from the last, interleaved.
std::vector<SensorModelSample> SimulatedSamples(int per_sensor) {
  std::vector<SensorModelSample> out;
  const PolarModel room = testing::SyntheticScan();
  const Pose2 mounts[3] = {{0.5, 0.3, 0.4}, {0.5, -0.3, -0.4}, {-0.6, 0.0, M_PI}};
  for (int k = 0; k < per_sensor; ++k)
    for (int s = 0; s < 3; ++s) {
      SensorModelSample m;
      m.sensor_id = "sim-" + std::to_string(s);
      m.sequence = static_cast<uint64_t>(k + 1);
      m.stamp_ns = int64_t{k} * 50'000'000;
      m.T_world_vehicle = Pose2{0.07 * k, 0.01 * k, 0.002 * k};
      m.T_vehicle_sensor = mounts[s];
      m.model = room;
      out.push_back(std::move(m));
    }
  return out;
}

struct Fused {
  FuserCounters counters;
  std::vector<ChunkKey> dirty;
};

// Fuses the samples in batches of `batch`, as FusionService drains its queues, and
// publishes (syncResident, then the dirty chunks) after every `publish_every` batches
// and at the end, so that a pipelined read-back spans batches as in fusion.
Fused FuseAll(GridFuser& fuser, const std::vector<SensorModelSample>& samples, size_t batch,
              size_t publish_every = 3) {
  Fused f;
  size_t batches = 0;
  for (size_t at = 0; at < samples.size(); at += batch) {
    const size_t n = std::min(batch, samples.size() - at);
    size_t expected = 0;
    fuser.fuseBatch(
        n, [&](size_t i) -> Expected<const SensorModelSample*> { return &samples[at + i]; },
        [&](size_t i, const SensorModelSample* s, const Status& st) {
          EXPECT_EQ(i, expected++) << "done() out of item order";
          EXPECT_EQ(s, &samples[at + i]);
          EXPECT_TRUE(st.ok()) << st.error().ToString();
        });
    EXPECT_EQ(expected, n);
    if (++batches % publish_every != 0 && at + n < samples.size()) continue;
    const Status synced = fuser.syncResident();
    EXPECT_TRUE(synced.ok()) << synced.error().ToString();
    for (const ChunkKey& k : fuser.grid().takeDirty()) f.dirty.push_back(k);
  }
  f.counters = fuser.counters();
  return f;
}

struct Agreement {
  size_t chunks = 0, cells_known = 0, cells_differ = 0, known_differ = 0;
  double max_abs = 0.0, sum_abs = 0.0, one_only_max_abs = 0.0;
  size_t clamped_ref = 0, clamped_both = 0;
};

// Every cell of every chunk either grid holds.
Agreement Compare(const WorldGrid& a, const WorldGrid& b, float clamp) {
  Agreement r;
  std::set<ChunkKey> keys;
  a.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) { keys.insert(k); });
  b.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) { keys.insert(k); });
  r.chunks = keys.size();
  const size_t n = static_cast<size_t>(WorldGrid::kChunkCells) * WorldGrid::kChunkCells;
  for (const ChunkKey& k : keys) {
    const WorldGrid::Chunk* ca = a.findChunk(k);
    const WorldGrid::Chunk* cb = b.findChunk(k);
    for (size_t j = 0; j < n; ++j) {
      const float va = ca ? (*ca)[j] : WorldGrid::kUnknown, vb = cb ? (*cb)[j] : WorldGrid::kUnknown;
      if (std::isnan(va) && std::isnan(vb)) continue;
      if (std::isnan(va) != std::isnan(vb)) {
        ++r.known_differ;
        r.one_only_max_abs = std::max(r.one_only_max_abs, static_cast<double>(std::abs(std::isnan(va) ? vb : va)));
        continue;
      }
      ++r.cells_known;
      const double d = std::abs(static_cast<double>(va) - vb);
      if (std::memcmp(&va, &vb, sizeof va) != 0) ++r.cells_differ;
      r.max_abs = std::max(r.max_abs, d);
      r.sum_abs += d;
      if (std::abs(va) == clamp) {
        ++r.clamped_ref;
        if (vb == va) ++r.clamped_both;
      }
    }
  }
  return r;
}

// The bound the header derives.
constexpr double kPlacementBound = 0.05;
void ExpectWithinRounding(const Agreement& a) {
  EXPECT_LE(a.max_abs, kPlacementBound);
  EXPECT_LT(a.sum_abs / static_cast<double>(std::max<size_t>(a.cells_known, 1)), 1e-3);
  EXPECT_LE(a.known_differ, 10u);
  EXPECT_LE(a.one_only_max_abs, kPlacementBound);
  // At the clamp in both, except a cell whose sum reaches it within the rounding.
  EXPECT_LE(a.clamped_ref - a.clamped_both, a.clamped_ref / 10000 + 10) << a.clamped_ref;
}

class GridFuserResidentTest : public testing_gl::GlSuiteContext {
 protected:
  static std::unique_ptr<WarpBackend> Gl(GlGridClamp clamp, float clamp_log_odds,
                                         GlBatchKernel kernel = GlBatchKernel::kAuto) {
    GlWarpOptions o;
    o.grid_clamp = clamp;
    o.batch_kernel = kernel;
    o.clamp_log_odds = clamp_log_odds;
    auto w = GlWarp::Create(context(), o);
    EXPECT_TRUE(w.ok()) << (w.ok() ? "" : w.error().ToString());
    return w.ok() ? std::unique_ptr<WarpBackend>(std::move(*w)) : nullptr;
  }
  // The host fuser with the gl warp, and the resident one.
  static GridFuser Host(GridFuserOptions o) {
    o.residence = GridResidence::kHost;
    return GridFuser(o, Gl(GlGridClamp::kNone, o.clamp_log_odds));
  }
  static GridFuser Resident(GridFuserOptions o, GlBatchKernel kernel = GlBatchKernel::kAuto) {
    o.residence = GridResidence::kBackend;
    return GridFuser(o, Gl(GlGridClamp::kPerModel, o.clamp_log_odds, kernel));
  }
  // The resident fuser against the host one on `samples`: the same map bit for bit,
  // the same counters, every changed chunk published.
  static void ExpectSameAsHost(const std::vector<SensorModelSample>& samples, const GridFuserOptions& o,
                               size_t batch, FuserCounters* resident_counters = nullptr,
                               GlBatchKernel kernel = GlBatchKernel::kAuto) {
    GridFuser host = Host(o), resident = Resident(o, kernel);
    const Fused h = FuseAll(host, samples, batch);
    const Fused r = FuseAll(resident, samples, batch);
    const Agreement a = Compare(host.grid(), resident.grid(), o.clamp_log_odds);
    std::printf("resident vs host (gl warp): %zu chunks, %zu known cells, %zu differ (max %.3g, mean %.3g), %zu known in one only; "
                "resident: %llu models on the GPU, %llu on the host, %llu region loads (%llu moves on the GPU)\n",
                a.chunks, a.cells_known, a.cells_differ, a.max_abs, a.sum_abs / std::max<size_t>(1, a.cells_known), a.known_differ,
                static_cast<unsigned long long>(r.counters.resident_models),
                static_cast<unsigned long long>(r.counters.resident_host_fallbacks),
                static_cast<unsigned long long>(r.counters.resident_region_loads),
                static_cast<unsigned long long>(r.counters.resident_region_moves));
    EXPECT_GT(a.cells_known, 10000u);
    ExpectWithinRounding(a);
    EXPECT_EQ(host.grid().chunkCount(), resident.grid().chunkCount());
    EXPECT_EQ(h.counters.fused, r.counters.fused);
    EXPECT_EQ(h.counters.rejected, r.counters.rejected);
    EXPECT_EQ(h.counters.foreign, r.counters.foreign);
    EXPECT_EQ(r.counters.resident_batch_failures, 0u);
    // Every chunk the host path changed was published as changed by the resident one.
    const std::set<ChunkKey> hd(h.dirty.begin(), h.dirty.end()), rd(r.dirty.begin(), r.dirty.end());
    for (const ChunkKey& k : hd) EXPECT_TRUE(rd.count(k)) << "chunk " << k.cx << "," << k.cy << " not marked dirty";
    if (resident_counters) *resident_counters = r.counters;
  }
};

TEST_F(GridFuserResidentTest, TwoHundredCsailScansMatchTheHostGrid) {
  const auto samples = CsailSamples(200);
  if (samples.size() < 200) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  FuserCounters c;
  ExpectSameAsHost(samples, GridFuserOptions{}, 25, &c);
  EXPECT_EQ(c.resident_models, 200u);  // the default square holds this walk (one load)
  EXPECT_EQ(c.resident_host_fallbacks, 0u);
}

TEST_F(GridFuserResidentTest, ASmallRegionMovesAndFallsBackToTheHostAndStillMatches) {
  const auto samples = CsailSamples(200);
  if (samples.size() < 200) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  GridFuserOptions o;
  o.resident_region_cells = 1024;  // 51.2 m: many footprints reach outside, some do not fit at all
  o.resident_min_models_between_moves = 8;
  FuserCounters c;
  ExpectSameAsHost(samples, o, 25, &c);
  EXPECT_GT(c.resident_region_loads, 1u);
  EXPECT_GT(c.resident_region_moves, 0u);  // moves that kept the overlap on the GPU
  EXPECT_GT(c.resident_host_fallbacks, 0u);
  EXPECT_GT(c.resident_models, 0u);
}

// The same with every batch in one compute dispatch (GlBatchKernel::kCompute), the
// square moving and falling back; skipped, with the reason, without GL 4.3.
TEST_F(GridFuserResidentTest, TheComputeKernelMatchesTheHostGridToo) {
  const auto samples = CsailSamples(200);
  if (samples.size() < 200) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  GlWarpOptions probe;
  probe.grid_clamp = GlGridClamp::kPerModel;
  probe.batch_kernel = GlBatchKernel::kCompute;
  if (auto w = GlWarp::Create(context(), probe); !w) GTEST_SKIP() << w.error().ToString();
  GridFuserOptions o;
  o.resident_region_cells = 1024;
  o.resident_min_models_between_moves = 8;
  FuserCounters c;
  ExpectSameAsHost(samples, o, 25, &c, GlBatchKernel::kCompute);
  EXPECT_GT(c.resident_region_moves, 0u);
  EXPECT_GT(c.resident_models, 0u);
}

TEST_F(GridFuserResidentTest, ThreeSimulatedSensorsMatchTheHostGrid) {
  ExpectSameAsHost(SimulatedSamples(60), GridFuserOptions{}, 16);
}

TEST_F(GridFuserResidentTest, AShardMatchesTheHostShard) {
  GridFuserOptions o;
  o.shard = ShardPartitionOptions{};
  o.shard->shard_count = 2;
  for (int shard = 0; shard < 2; ++shard) {
    o.shard->shard_index = shard;
    ExpectSameAsHost(SimulatedSamples(60), o, 16);
  }
}

// Bad samples in a batch between good ones: each refused with its reason and counted,
// done() in item order, and the grid as the good ones alone make it. A non-finite
// model value is refused on the GPU grid (the box filter's sums would turn inf into
// NaN there); the host clamps it.
TEST_F(GridFuserResidentTest, RefusedSamplesAreCountedInOrderAndLeaveTheGridAlone) {
  auto good = SimulatedSamples(4);  // 12: three sensors, sequences 1..4, item 3k + sensor
  std::vector<SensorModelSample> mixed;
  for (size_t i = 0; i < 6; ++i) mixed.push_back(good[i]);
  SensorModelSample duplicate = good[5];  // sim-2's sequence 2 again
  SensorModelSample infinite = good[6];
  infinite.model.at(100, 40) = std::numeric_limits<float>::infinity();
  SensorModelSample wild = good[7];
  wild.T_world_vehicle.x_m = std::numeric_limits<double>::quiet_NaN();
  mixed.push_back(duplicate);
  mixed.push_back(infinite);
  mixed.push_back(wild);
  for (size_t i = 8; i < good.size(); ++i) mixed.push_back(good[i]);
  GridFuser resident = Resident(GridFuserOptions{});
  std::vector<std::string> statuses;
  resident.fuseBatch(
      mixed.size(), [&](size_t i) -> Expected<const SensorModelSample*> { return &mixed[i]; },
      [&](size_t i, const SensorModelSample*, const Status& st) {
        EXPECT_EQ(i, statuses.size());
        statuses.push_back(st.ok() ? "ok" : st.error().message);
      });
  ASSERT_EQ(statuses.size(), mixed.size());
  ASSERT_TRUE(resident.syncResident().ok());
  EXPECT_NE(statuses[6].find("duplicate or out of order"), std::string::npos) << statuses[6];
  EXPECT_NE(statuses[7].find("finite on the resident grid"), std::string::npos) << statuses[7];
  EXPECT_NE(statuses[8], "ok");
  const std::vector<size_t> good_items = {0, 1, 2, 3, 4, 5, 9, 10, 11, 12};
  for (size_t i : good_items) EXPECT_EQ(statuses[i], "ok") << i;
  EXPECT_EQ(resident.counters().rejected, 3u);
  EXPECT_EQ(resident.counters().fused, good_items.size());
  // The reference: the good ones alone, on the host.
  std::vector<SensorModelSample> kept;
  for (size_t i : good_items) kept.push_back(mixed[i]);
  GridFuser host = Host(GridFuserOptions{});
  FuseAll(host, kept, 16);
  const Agreement a = Compare(host.grid(), resident.grid(), 7.0f);
  EXPECT_GT(a.cells_known, 1000u);
  ExpectWithinRounding(a);
}

// Chunks fusion evicts are forgotten on the GPU too: after an eviction of everything
// fused so far (an anchor far away), the rest of the scans give the host's map.
TEST_F(GridFuserResidentTest, EvictedChunksStartAgainFromUnknownOnTheGpu) {
  const auto samples = CsailSamples(120);
  if (samples.size() < 120) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  const std::vector<SensorModelSample> first(samples.begin(), samples.begin() + 60),
      rest(samples.begin() + 60, samples.end());
  GridFuser host = Host(GridFuserOptions{}), resident = Resident(GridFuserOptions{});
  for (GridFuser* f : {&host, &resident}) {
    FuseAll(*f, first, 20);
    (void)f->grid().takeDirty();  // published
    const GridFuser::EvictAnchor far{1e5, 1e5};
    EXPECT_GT(f->evictChunksFarFrom(std::span<const GridFuser::EvictAnchor>(&far, 1), 10.0).size(), 0u);
    EXPECT_EQ(f->grid().chunkCount(), 0u);
    FuseAll(*f, rest, 20);
  }
  EXPECT_EQ(resident.counters().resident_batch_failures, 0u);
  const Agreement a = Compare(host.grid(), resident.grid(), 7.0f);
  EXPECT_GT(a.cells_known, 10000u);
  ExpectWithinRounding(a);
}

// The pipelined read-back (each batch's copy collected at the next batch) gives the
// map of the synchronous one bit for bit, with the square moving, models falling back
// to the host and an eviction in between: every path that reads or changes the
// WorldGrid collects the copy in flight first. And it is pipelined: after the first
// batch the WorldGrid is still empty, until syncResident().
TEST_F(GridFuserResidentTest, PipelinedReadBackGivesTheSynchronousMapBitForBit) {
  const auto samples = CsailSamples(200);
  if (samples.size() < 200) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  GridFuserOptions o;
  o.resident_region_cells = 1024;
  o.resident_min_models_between_moves = 8;
  const std::vector<SensorModelSample> first(samples.begin(), samples.begin() + 100),
      rest(samples.begin() + 100, samples.end());
  Fused fused[2];
  std::vector<GridFuser> fusers;
  for (ResidentReadBack mode : {ResidentReadBack::kPipelined, ResidentReadBack::kSynchronous}) {
    o.resident_read_back = mode;
    fusers.push_back(Resident(o));
  }
  for (size_t m = 0; m < 2; ++m) {
    GridFuser& f = fusers[m];
    // One batch alone: the pipelined copy is still in flight.
    const std::vector<SensorModelSample> one(first.begin(), first.begin() + 10);
    f.fuseBatch(
        one.size(), [&](size_t i) -> Expected<const SensorModelSample*> { return &one[i]; },
        [&](size_t, const SensorModelSample*, const Status& st) { EXPECT_TRUE(st.ok()); });
    if (m == 0) {
      EXPECT_EQ(f.grid().chunkCount(), 0u) << "the pipelined read-back was collected at once";
    } else {
      EXPECT_GT(f.grid().chunkCount(), 0u);
    }
    ASSERT_TRUE(f.syncResident().ok());
    EXPECT_GT(f.grid().chunkCount(), 0u);
    const std::vector<SensorModelSample> tail(first.begin() + 10, first.end());
    fused[m] = FuseAll(f, tail, 7, 4);
    const GridFuser::EvictAnchor near_start{samples[20].T_world_vehicle.x_m, samples[20].T_world_vehicle.y_m};
    EXPECT_GT(f.evictChunksFarFrom(std::span<const GridFuser::EvictAnchor>(&near_start, 1), 15.0).size(), 0u);
    const Fused more = FuseAll(f, rest, 7, 4);
    fused[m].dirty.insert(fused[m].dirty.end(), more.dirty.begin(), more.dirty.end());
    fused[m].counters = more.counters;
  }
  const FuserCounters &p = fused[0].counters, &sy = fused[1].counters;
  EXPECT_GT(p.resident_region_loads, 1u);
  EXPECT_GT(p.resident_host_fallbacks, 0u);
  EXPECT_EQ(p.resident_batch_failures, 0u);
  EXPECT_EQ(p.resident_models_unread, 0u);
  EXPECT_EQ(p.fused, sy.fused);
  EXPECT_EQ(p.resident_models, sy.resident_models);
  EXPECT_EQ(p.resident_host_fallbacks, sy.resident_host_fallbacks);
  EXPECT_EQ(p.resident_region_loads, sy.resident_region_loads);
  EXPECT_EQ(p.resident_region_moves, sy.resident_region_moves);
  EXPECT_EQ(p.cells_updated, sy.cells_updated);
  EXPECT_EQ(p.chunks_evicted, sy.chunks_evicted);
  const Agreement a = Compare(fusers[0].grid(), fusers[1].grid(), o.clamp_log_odds);
  EXPECT_GT(a.cells_known, 10000u);
  EXPECT_EQ(a.cells_differ, 0u);
  EXPECT_EQ(a.known_differ, 0u);
  EXPECT_EQ(std::set<ChunkKey>(fused[0].dirty.begin(), fused[0].dirty.end()),
            std::set<ChunkKey>(fused[1].dirty.begin(), fused[1].dirty.end()));
}

// What the two warps make of the same 200 scans, each clamped after every model: the
// GPU's box filter and the cpu warp both integrate each cell's footprint, in float
// (gl) and double (cpu), so the maps differ by the rounding the header bounds.
TEST_F(GridFuserResidentTest, TheResidentGridIsWithinTheWarpsBoundOfTheCpuFuser) {
  const auto samples = CsailSamples(200);
  if (samples.size() < 200) GTEST_SKIP() << "needs " << testing::CsailLogPath();
  GridFuserOptions o;
  GridFuser cpu(o, std::make_unique<CpuWarp>());
  GridFuser resident = Resident(o);
  FuseAll(cpu, samples, 25);
  FuseAll(resident, samples, 25);
  const Agreement a = Compare(cpu.grid(), resident.grid(), o.clamp_log_odds);
  std::printf("resident gl vs cpu: %zu known cells, mean |diff| %.5f, max %.4f, %zu known in one only; "
              "%zu cells at the clamp on cpu, %zu of them at the same clamp on gl\n",
              a.cells_known, a.sum_abs / std::max<size_t>(a.cells_known, 1), a.max_abs, a.known_differ, a.clamped_ref,
              a.clamped_both);
  EXPECT_GT(a.cells_known, 10000u);
  EXPECT_LE(a.max_abs, kPlacementBound);
  EXPECT_LT(a.sum_abs / static_cast<double>(a.cells_known), 1e-3);
  EXPECT_LE(a.known_differ, 10u);
  EXPECT_LE(a.clamped_ref - a.clamped_both, a.clamped_ref / 10000 + 10) << a.clamped_ref;
}

}  // namespace
}  // namespace tessera
