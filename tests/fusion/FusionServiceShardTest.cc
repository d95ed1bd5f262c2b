// Fusion split by region (fusion/ShardPartition.h) inside the service: the same
// models fused by one unsharded service and by N sharded ones give, together, the
// unsharded grid cell for cell, each chunk in exactly one shard, and each shard skips
// as foreign exactly the models whose footprint the partition says touch none of its
// chunks, and warps only the bands of rows its super-tiles lie in (cpu, sampling) or
// the whole footprint (line).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <ostream>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "fusion/CpuWarp.h"
#include "fusion/FusionService.h"
#include "fusion/LineWarp.h"
#include "fusion/ModelFootprint.h"
#include "fusion/SamplingWarp.h"
#include "fusion/ShardPartition.h"
#include "fusion/cpu/SimdLevel.h"
#include "tests/fusion/NoteRecordingSink.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::TestDecoder;
using testing_models::TestModel;

constexpr double kCellM = 0.5;  // chunks of 32 m

// A scan: free up to each beam's hit, occupied at it, nothing beyond. Wide ones span
// several chunks (and shards), narrow short ones lie inside one chunk.
SensorModelSample Scan(std::mt19937& rng, const std::string& id, uint64_t seq, bool narrow) {
  std::uniform_real_distribution<double> pos(-120.0, 120.0), yaw(-M_PI, M_PI);
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.stamp_ns = static_cast<int64_t>(seq) * 100'000'000;
  s.T_world_vehicle = {pos(rng), pos(rng), yaw(rng)};
  const int beams = narrow ? 3 : 61;
  const double span = narrow ? 0.1 : 1.5 * M_PI;
  const int cells = narrow ? 6 : 40;
  s.model = PolarModel({-0.5 * span, span / (beams - 1), beams, span / (beams - 1)}, {0.0, 1.0, cells});
  std::uniform_int_distribution<int> hit(narrow ? 2 : 5, cells - 1);
  for (int b = 0; b < beams; ++b) {
    const int h = hit(rng);
    for (int i = 0; i < h; ++i) s.model.at(b, i) = -0.4f;
    s.model.at(b, h) = 0.85f;
  }
  return s;
}

struct Service {
  NoteRecordingSink sink;
  std::unique_ptr<FusionService> service;
};

struct Config {
  int shard_count;
  int super_tile_chunks;
  int lanes;
  double safety_radius_m;
  std::string backend = "sampling";  // cpu and sampling warp bands, line the whole footprint (GridFuser.cc)
};

void PrintTo(const Config& c, std::ostream* os) {
  *os << c.shard_count << " shards, tiles of " << c.super_tile_chunks << " chunks, " << c.lanes << " lanes, safety "
      << c.safety_radius_m << " m, " << c.backend;
}

std::unique_ptr<WarpBackend> Backend(const std::string& name) {
  if (name == "cpu") {
    CpuWarpOptions o;
    o.thread_count = 1;
    return std::make_unique<CpuWarp>(o);
  }
  if (name == "line") return std::make_unique<LineWarp>();
  return std::make_unique<SamplingWarp>();
}

class ShardedFusion : public ::testing::TestWithParam<Config> {
 protected:
  std::unique_ptr<Service> Make(std::optional<ShardPartitionOptions> shard) {
    const Config& c = GetParam();
    FusionServiceOptions o;
    o.fuser.cell_m = kCellM;
    o.fuser.safety_radius_m = c.safety_radius_m;
    o.fuser.shard = shard;
    o.evict_radius_m = 0.0;  // eviction depends on each grid's chunk count: off, to compare whole grids
    EXPECT_TRUE(o.validate().ok());
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    for (int i = 0; i < c.lanes; ++i) lanes.push_back(Backend(c.backend));
    auto s = std::make_unique<Service>();
    FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
    s->service = std::make_unique<FusionService>(o, std::move(lanes), decoder_, s->sink, clock);
    s->service->start(mono_ns_);
    return s;
  }

  int64_t wall_ns_ = 1'000'000'000'000, mono_ns_ = 5'000'000'000;
  TestDecoder decoder_;
};

TEST_P(ShardedFusion, ShardsTogetherEqualTheUnshardedGridAndSkipWhatThePartitionPredicts) {
  const Config& c = GetParam();
  const int n = c.shard_count;
  auto whole = Make(std::nullopt);
  std::vector<std::unique_ptr<Service>> shards;
  std::vector<ShardPartition> parts;
  for (int i = 0; i < n; ++i) {
    const ShardPartitionOptions po{i, n, c.super_tile_chunks};
    shards.push_back(Make(po));
    parts.emplace_back(po);
  }

  // The sequence: 5 sensors, wide and narrow scans, and each sensor's first scan sent
  // twice (the copy is a duplicate everywhere, also where the first was foreign).
  std::mt19937 rng(20);
  std::vector<SensorModelSample> sequence;
  std::vector<bool> duplicate;
  for (uint64_t seq = 1; seq <= 10; ++seq)
    for (int k = 0; k < 5; ++k) {
      sequence.push_back(Scan(rng, "s" + std::to_string(k), seq, (seq + k) % 3 == 0));
      duplicate.push_back(false);
      if (seq == 1) {
        sequence.push_back(sequence.back());
        duplicate.push_back(true);
      }
    }

  // What the partition predicts: a shard skips a model whose footprint touches none of
  // its chunks, and warps the bands ShardPartition::ownedBands gives of the others.
  std::vector<uint64_t> expected_foreign(static_cast<size_t>(n), 0);
  std::vector<uint64_t> band_cells(static_cast<size_t>(n), 0), footprint_cells(static_cast<size_t>(n), 0);
  uint64_t accepted = 0, straddling = 0, duplicates_of_foreign = 0, whole_cells = 0;
  const std::unique_ptr<WarpBackend> warp = Backend(c.backend);
  SparsePatch patch;
  std::vector<CellBounds> bands;
  for (size_t m = 0; m < sequence.size(); ++m) {
    const SensorModelSample& s = sequence[m];
    const CellBounds fp = ModelFootprint(s.model, s.T_world_sensor(), kCellM);
    const ShardSet touched = parts[0].shardsTouching(fp);
    if (duplicate[m]) {
      duplicates_of_foreign += touched.count() < static_cast<size_t>(n) ? 1 : 0;
      continue;
    }
    ++accepted;
    straddling += touched.count() > 1 ? 1 : 0;
    ASSERT_TRUE(warp->warpSparse(s.model, s.T_world_sensor(), fp, kCellM, patch).ok());
    whole_cells += patch.values.size();
    for (int i = 0; i < n; ++i) {
      const size_t k = static_cast<size_t>(i);
      EXPECT_EQ(parts[k].touches(fp), touched.test(k));
      expected_foreign[k] += touched.test(k) ? 0 : 1;
      if (!touched.test(k)) continue;
      footprint_cells[k] += patch.values.size();
      parts[k].ownedBands(fp, bands);
      SparsePatch piece;
      for (const CellBounds& band : bands) {
        ASSERT_TRUE(warp->warpSparse(s.model, s.T_world_sensor(), band, kCellM, piece).ok());
        band_cells[k] += piece.values.size();
      }
    }
  }
  // The sequence tests what it should: models that span shards, models foreign to
  // every shard in turn, and a duplicate whose original some shard skipped.
  EXPECT_GT(straddling, 0u);
  for (int i = 0; i < n; ++i) EXPECT_GT(expected_foreign[static_cast<size_t>(i)], 0u) << "shard " << i;
  EXPECT_GT(duplicates_of_foreign, 0u);

  // Fused in batches of whatever is queued, as the loop does.
  for (size_t m = 0; m < sequence.size(); ++m) {
    auto feed = [&](Service& s) {
      auto wire = std::make_unique<TestModel>();
      wire->sample = sequence[m];
      s.service->accept(sequence[m].sensor_id, sequence[m].sequence, WriterKey{1}, std::move(wire), wall_ns_, mono_ns_);
    };
    feed(*whole);
    for (auto& s : shards) feed(*s);
    if (m % 7 == 6) {
      while (whole->service->fuseBatch() > 0) {
      }
      for (auto& s : shards)
        while (s->service->fuseBatch() > 0) {
        }
    }
  }
  whole->service->finish();
  for (auto& s : shards) s->service->finish();

  // Cell for cell: every chunk of the unsharded grid is in its owner's grid and in no other.
  const WorldGrid& g = whole->service->fuser().grid();
  ASSERT_GT(g.chunkCount(), static_cast<size_t>(4 * n));
  size_t shard_chunks = 0;
  for (auto& s : shards) shard_chunks += s->service->fuser().grid().chunkCount();
  EXPECT_EQ(shard_chunks, g.chunkCount()) << "a shard created a chunk the unsharded grid lacks, or one is missing";
  g.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& expected) {
    const int owner = parts[0].shardOfChunk(k);
    for (int i = 0; i < n; ++i) {
      const WorldGrid::Chunk* got = shards[static_cast<size_t>(i)]->service->fuser().grid().findChunk(k);
      if (i != owner) {
        EXPECT_EQ(got, nullptr) << "chunk (" << k.cx << ", " << k.cy << ") in shard " << i << ", owned by " << owner;
        continue;
      }
      ASSERT_NE(got, nullptr) << "chunk (" << k.cx << ", " << k.cy << ") missing from its shard " << i;
      // Bit for bit (NaN, never observed, included): only the chunks' assignment differs.
      ASSERT_EQ(std::memcmp(got->data(), expected.data(), expected.size() * sizeof(float)), 0)
          << "chunk (" << k.cx << ", " << k.cy << ") of shard " << i;
    }
  });
  for (size_t i = 0; i < shards.size(); ++i)
    shards[i]->service->fuser().grid().forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) {
      EXPECT_TRUE(parts[i].ownsChunk(k)) << "chunk (" << k.cx << ", " << k.cy << ") in shard " << i;
    });

  // Counters: the foreign ones are the partition's; fused and foreign make up the accepted.
  const FusionStats ws = whole->service->stats();
  EXPECT_EQ(ws.fused, accepted);
  EXPECT_EQ(ws.cells_warped, whole_cells);
  EXPECT_EQ(ws.received_foreign, 0u);
  EXPECT_EQ(ws.shard_count, 1);
  EXPECT_EQ(ws.rejected, sequence.size() - accepted);
  for (int i = 0; i < n; ++i) {
    Service& s = *shards[static_cast<size_t>(i)];
    const FusionStats st = s.service->stats();
    EXPECT_EQ(st.received_foreign, expected_foreign[static_cast<size_t>(i)]) << "shard " << i;
    EXPECT_EQ(st.fused + st.received_foreign, accepted) << "shard " << i;
    EXPECT_EQ(st.rejected, ws.rejected) << "shard " << i << ": the duplicates are rejected everywhere";
    EXPECT_EQ(st.shard_index, i);
    EXPECT_EQ(st.shard_count, n);
    // The cpu and sampling backends warp only the rows of this shard's super-tiles: fewer
    // cells than the footprints of the models it fuses; line warps those footprints.
    const size_t k = static_cast<size_t>(i);
    if (c.backend == "line") {
      EXPECT_EQ(st.cells_warped, footprint_cells[k]) << "shard " << i;
    } else {
      EXPECT_EQ(st.cells_warped, band_cells[k]) << "shard " << i;
      EXPECT_LT(st.cells_warped, footprint_cells[k]) << "shard " << i;
    }
    uint64_t per_sensor_foreign = 0;
    for (const auto& [id, sensor] : st.sensors) per_sensor_foreign += sensor.foreign;
    EXPECT_EQ(per_sensor_foreign, st.received_foreign);
    ASSERT_FALSE(s.sink.status.empty());
    const FusionStatusReport& report = s.sink.status.back();
    EXPECT_EQ(report.shard_index, i);
    EXPECT_EQ(report.shard_count, n);
    EXPECT_EQ(report.samples_foreign, st.received_foreign);
    EXPECT_EQ(report.samples_fused, st.fused);
  }
  ASSERT_FALSE(whole->sink.status.empty());
  EXPECT_EQ(whole->sink.status.back().shard_count, 1);
  EXPECT_EQ(whole->sink.status.back().samples_foreign, 0u);
}

INSTANTIATE_TEST_SUITE_P(
    Shards, ShardedFusion,
    ::testing::Values(Config{2, 1, 1, 0.0}, Config{3, 1, 1, 0.0}, Config{2, 2, 2, 0.0}, Config{3, 1, 2, 3.0},
                      Config{2, 1, 1, 3.0}, Config{2, 1, 1, 0.0, "cpu"}, Config{3, 1, 2, 3.0, "cpu"},
                      Config{4, 2, 1, 0.0, "cpu"}, Config{2, 1, 1, 3.0, "line"}),
    [](const ::testing::TestParamInfo<Config>& info) {
      const Config& c = info.param;
      return std::to_string(c.shard_count) + "Shards_Tile" + std::to_string(c.super_tile_chunks) + "_Lanes" +
             std::to_string(c.lanes) + (c.safety_radius_m > 0.0 ? "_SafetyRadius" : "") + "_" + c.backend;
    });

// What GridFuser's bands rest on: a backend that warps bands gives every cell of a band
// the bits it has in the warp of the whole footprint. At 5 cm and 40 m, so that the
// cpu warp's rounding would show: a window starting at its first owned super-tile
// instead of the footprint's left edge changes a few cells in a million in the last bit.
TEST(ShardedFusionBands, EachCellOfABandIsTheWholeFootprintsBitForBit) {
  constexpr double kCell = 0.05;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-50.0, 50.0), yaw(-M_PI, M_PI);
  std::uniform_int_distribution<int> hit(5, 799);
  std::vector<std::pair<std::string, std::unique_ptr<WarpBackend>>> backends;
  for (cpu::SimdLevel level : {cpu::SimdLevel::kSse2, cpu::SimdLevel::kBest}) {
    CpuWarpOptions o;
    o.thread_count = 1;
    o.simd = level;
    backends.emplace_back("cpu " + std::string(cpu::SimdLevelName(cpu::ResolveSimdLevel(level))),
                          std::make_unique<CpuWarp>(o));
  }
  backends.emplace_back("sampling", std::make_unique<SamplingWarp>());
  std::vector<CellBounds> bands;
  SparsePatch whole, piece;
  GridPatch want, got;
  for (auto& [name, warp] : backends) {
    size_t compared = 0;
    for (int trial = 0; trial < (name == "sampling" ? 1 : 8); ++trial) {
      PolarModel m({-0.75 * M_PI, 1.5 * M_PI / 180, 181, 1.5 * M_PI / 180}, {0.0, 0.05, 800});
      for (int b = 0; b < 181; ++b) {
        const int h = hit(rng);
        for (int i = 0; i < h; ++i) m.at(b, i) = -0.4f;
        m.at(b, h) = 0.85f;
      }
      const Pose2 T{pos(rng), pos(rng), yaw(rng)};
      const CellBounds fp = ModelFootprint(m, T, kCell);
      ASSERT_TRUE(warp->warpSparse(m, T, fp, kCell, whole).ok());
      for (int shard = 0; shard < 2; ++shard) {
        ShardPartition(ShardPartitionOptions{shard, 2, 1}).ownedBands(fp, bands);
        for (const CellBounds& band : bands) {
          ASSERT_TRUE(warp->warpSparse(m, T, band, kCell, piece).ok());
          want.reset(band, kCell);
          got.reset(band, kCell);
          whole.toDense(want);
          piece.toDense(got);
          ASSERT_EQ(std::memcmp(want.values.data(), got.values.data(), want.values.size() * sizeof(float)), 0)
              << name << ", trial " << trial << ", band rows " << band.min_y << ".." << band.max_y;
          compared += want.values.size();
        }
      }
    }
    EXPECT_GT(compared, 1'000'000u) << name;
  }
}

// One shard of one is the unsharded fuser itself: no partition, nothing foreign.
TEST(ShardedFusionOptions, OneShardIsUnsharded) {
  GridFuserOptions o;
  o.shard = ShardPartitionOptions{0, 1, 8};
  ASSERT_TRUE(o.validate().ok());
  GridFuser f(o, std::make_unique<SamplingWarp>());
  EXPECT_EQ(f.shard(), nullptr);
  o.shard = ShardPartitionOptions{1, 2, 8};
  GridFuser g(o, std::make_unique<SamplingWarp>());
  ASSERT_NE(g.shard(), nullptr);
  EXPECT_EQ(g.shard()->options().shard_index, 1);
}

TEST(ShardedFusionOptions, AnInvalidShardIsRefusedByTheServiceOptions) {
  FusionServiceOptions o;
  o.fuser.shard = ShardPartitionOptions{2, 2, 8};
  const Status s = o.validate();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "shard index must be in [0, 2), got 2");
}

}  // namespace
}  // namespace tessera
