#include "fusion/GridFuser.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "components/DiracModel.h"
#include "fusion/OccupancyRaster.h"
#include "fusion/RollingWindow.h"
#include "fusion/CpuWarp.h"
#include "fusion/SamplingWarp.h"

namespace tessera {
namespace {

SensorModelSample Sample(const std::string& id, uint64_t seq, float v) {
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.model = PolarModel({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 4});
  for (int i = 0; i < 4; ++i) s.model.at(0, i) = v;
  return s;
}

GridFuser MakeFuser() {
  GridFuserOptions o;
  o.cell_m = 0.5;
  o.clamp_log_odds = 7.0f;
  return GridFuser(o, std::make_unique<SamplingWarp>());
}

TEST(GridFuser, SumsAcrossSensorsAndTimeThenClamps) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 1, 2.0f)).ok());
  ASSERT_TRUE(f.fuse(Sample("b", 1, 1.5f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), 3.5f);  // (2.25, 0.25): inside both
  ASSERT_TRUE(f.fuse(Sample("a", 2, 6.0f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), 7.0f);  // clamped
  EXPECT_TRUE(std::isnan(f.grid().get(-4, 0)));  // behind: never observed
  EXPECT_EQ(f.counters().fused, 3u);
  EXPECT_EQ(f.sensors().at("a").fused, 2u);
}

TEST(GridFuser, RejectsDuplicatesAndOutOfOrderWithoutTouchingTheMap) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 5, 1.0f)).ok());
  const float before = f.grid().get(4, 0);
  auto dup = f.fuse(Sample("a", 5, 1.0f));
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error().message.find("out of order"), std::string::npos);
  EXPECT_FALSE(f.fuse(Sample("a", 3, 1.0f)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), before);
  EXPECT_EQ(f.sensors().at("a").out_of_order, 2u);
  EXPECT_EQ(f.counters().rejected, 2u);
  // A restarted sensor process starts again at sequence 1.
  EXPECT_TRUE(f.fuse(Sample("a", 1, 1.0f)).ok());
}

TEST(GridFuser, RejectsNaNModelsWhole) {
  GridFuser f = MakeFuser();
  SensorModelSample s = Sample("a", 1, 1.0f);
  s.model.at(0, 3) = NAN;
  EXPECT_FALSE(f.fuse(s).ok());
  EXPECT_EQ(f.grid().chunkCount(), 0u);  // nothing half-applied
}

TEST(GridFuser, RejectsNonFinitePosesAndHugeFootprints) {
  GridFuser f = MakeFuser();
  SensorModelSample s = Sample("a", 1, 1.0f);
  s.T_world_vehicle.x_m = INFINITY;
  EXPECT_FALSE(f.fuse(s).ok());
  SensorModelSample big;
  big.sensor_id = "b";
  big.sequence = 1;
  big.model = PolarModel({0.0, 0.0, 1, M_PI}, {0.0, 10.0, 60000});  // 600 km
  big.model.at(0, 59999) = 1.0f;
  auto r = f.fuse(big);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(f.grid().chunkCount(), 0u);
}

TEST(GridFuser, InfiniteUpdatesSaturateAtTheClamp) {
  GridFuser f = MakeFuser();
  ASSERT_TRUE(f.fuse(Sample("a", 1, -INFINITY)).ok());
  EXPECT_FLOAT_EQ(f.grid().get(4, 0), -7.0f);
}

// --- fusion at scale ---

LaserScan StraightAhead(double range_m) {
  LaserScan s;
  s.geometry = {-10.0 * M_PI / 180, M_PI / 180, 21, M_PI / 180};  // 21 beams of 1 degree around +x
  s.ranges_m.assign(21, static_cast<float>(range_m));
  return s;
}

// A moved obstacle clears within a fixed number of scans thanks to the clamp:
// cell (99, 0) (4.95..5.0 m ahead) is the hit of a wall at 5 m; the wall moves to
// 10 m and every scan then adds the Dirac model's "before the hit" value d < 0 to it.
// From +7 it reads free (L < 0) after floor(7/|d|) + 1 scans and fully free (-7)
// after ceil(14/|d|). docs/fusion.md quotes the numbers this prints.
TEST(GridFuser, AMovedObstacleClearsWithinTheClampedNumberOfScans) {
  GridFuserOptions o;  // 5 cm cells, clamp 7
  GridFuser f(o, std::make_unique<SamplingWarp>());
  const DiracModelOptions mo;  // defaults: u = 0.999, p_on = 0.95, 5 cm radial cells
  uint64_t seq = 0;
  auto fuse = [&](double range) {
    SensorModelSample s;
    s.sensor_id = "front";
    s.sequence = ++seq;
    auto m = BuildDiracModel(StraightAhead(range), mo);
    ASSERT_TRUE(m.ok());
    s.model = std::move(*m);
    ASSERT_TRUE(f.fuse(s).ok());
  };
  for (int i = 0; i < 20 && !(f.grid().get(99, 0) >= 7.0f); ++i) fuse(5.0);
  ASSERT_FLOAT_EQ(f.grid().get(99, 0), 7.0f) << "the wall never saturated the cell";
  // What one scan with the wall at 10 m writes into a cell well before its hit:
  // the model's l_emp for a hit in radial cell 200 (the cell lies inside one polar cell
  // radially and inside the fan angularly, so the warp's mean is that value).
  GridFuser probe(o, std::make_unique<SamplingWarp>());
  SensorModelSample ps;
  ps.sensor_id = "probe";
  ps.sequence = 1;
  ps.model = *BuildDiracModel(StraightAhead(10.0), mo);
  ASSERT_TRUE(probe.fuse(ps).ok());
  const float d = probe.grid().get(99, 0);
  const double l_emp = DiracLogOdds(200, ps.model.radial().cell_count, mo.prior_empty, mo.p_on).log_odds_before_hit;
  EXPECT_NEAR(d, l_emp, 1e-4);  // float sums of equal values
  ASSERT_LT(d, 0.0f);
  int to_free = 0, to_clear = 0;
  for (int n = 1; n <= 1000 && to_clear == 0; ++n) {
    fuse(10.0);
    if (to_free == 0 && f.grid().get(99, 0) < 0.0f) to_free = n;
    if (f.grid().get(99, 0) <= -7.0f) to_clear = n;
  }
  EXPECT_EQ(to_free, static_cast<int>(std::floor(7.0 / std::abs(d))) + 1);
  EXPECT_EQ(to_clear, static_cast<int>(std::ceil(14.0 / std::abs(d))));
  std::printf("Dirac default: l_emp = %.4f; a cell at +7 is free after %d scans, at -7 after %d\n", d, to_free, to_clear);
}

// One wide beam: free up to 0.25 m, a hit in ]0.25, 0.30], nothing behind.
SensorModelSample NearHit() {
  SensorModelSample s;
  s.sensor_id = "near";
  s.sequence = 1;
  s.model = PolarModel({0.0, 0.0, 1, M_PI}, {0.0, 0.05, 20});
  for (int i = 0; i < 5; ++i) s.model.at(0, i) = -1.0f;
  s.model.at(0, 5) = 4.0f;
  return s;
}

TEST(GridFuser, SafetyRadiusGivesNearCellsTheWorstCase) {
  GridFuserOptions o;
  o.cell_m = 0.5;  // a coarse cell holds free space and the hit
  GridFuser plain(o, std::make_unique<SamplingWarp>());
  ASSERT_TRUE(plain.fuse(NearHit()).ok());
  EXPECT_LT(plain.grid().get(0, 0), 1.0f);  // the hit is diluted by the area-weighted mean
  o.safety_radius_m = 1.0;
  GridFuser safe(o, std::make_unique<SamplingWarp>());
  ASSERT_TRUE(safe.fuse(NearHit()).ok());
  EXPECT_FLOAT_EQ(safe.grid().get(0, 0), 4.0f);  // the most occupied polar cell in it
  float worst = 0.0f;
  EXPECT_FALSE(WorstCaseInCell(NearHit().model, Pose2{}, 0.5, -2, 0, 4, &worst));  // behind the sensor
  o.safety_radius_m = -1.0;
  EXPECT_FALSE(o.validate().ok());
}

// The fuser adds the backend's sparse runs chunk-wise (WorldGrid::addRuns); that must
// be the dense warp of the footprint added cell by cell, the safety radius included
// (its worst cases land inside and outside the runs).
TEST(GridFuser, SparseFusionEqualsTheDensePatchAddedCellByCell) {
  PolarModel m({-M_PI / 2, M_PI / 180, 181, M_PI / 180}, {0.0, 0.05, 300});
  for (int b = 0; b < 181; ++b) {
    const int hit = 40 + (b * 37) % 250;
    for (int i = 0; i < hit; ++i) m.at(b, i) = -1.1f;
    m.at(b, hit) = 5.5f;
  }
  for (double safety : {0.0, 1.5}) {
    GridFuserOptions o;
    o.safety_radius_m = safety;
    GridFuser fuser(o, std::make_unique<CpuWarp>());
    WorldGrid reference(o.cell_m);
    for (int k = 0; k < 3; ++k) {
      SensorModelSample s;
      s.sensor_id = "s";
      s.sequence = static_cast<uint64_t>(k + 1);
      s.T_world_vehicle = {1.3 + 0.7 * k, -0.4 * k, 0.3 * k};
      s.model = m;
      ASSERT_TRUE(fuser.fuse(s).ok());
      const Pose2 T = s.T_world_sensor();
      GridPatch p;
      p.reset(ModelFootprint(m, T, o.cell_m), o.cell_m);
      ASSERT_TRUE(CpuWarp().warp(m, T, p).ok());
      for (int64_t iy = p.region.min_y; iy < p.region.max_y; ++iy)
        for (int64_t ix = p.region.min_x; ix < p.region.max_x; ++ix) {
          float v = p.at(ix, iy);
          const double dx = (ix + 0.5) * o.cell_m - T.x_m, dy = (iy + 0.5) * o.cell_m - T.y_m;
          float worst = 0.0f;
          if (safety > 0.0 && dx * dx + dy * dy <= safety * safety &&
              WorstCaseInCell(m, T, o.cell_m, ix, iy, 4, &worst))
            v = worst;
          reference.add(ix, iy, v, o.clamp_log_odds);
        }
    }
    ASSERT_EQ(fuser.grid().chunkCount(), reference.chunkCount());
    int64_t compared = 0;
    reference.forEachChunk([&](const ChunkKey& key, const WorldGrid::Chunk& c) {
      const WorldGrid::Chunk* got = fuser.grid().findChunk(key);
      ASSERT_NE(got, nullptr);
      for (size_t i = 0; i < c.size(); ++i) {
        if (std::isnan(c[i])) {
          ASSERT_TRUE(std::isnan((*got)[i]));
        } else {
          ASSERT_NEAR((*got)[i], c[i], 1e-5f) << "safety " << safety << " chunk " << key.cx << "," << key.cy;
          ++compared;
        }
      }
    });
    EXPECT_GT(compared, 20000);
    EXPECT_GE(fuser.counters().cells_updated, static_cast<uint64_t>(compared));  // a cell seen in several scans counts each time
  }
}

// fuseBatch() on two lanes must be fuse() in order: the same grid bit for bit, the
// same counters, the same error for each sample, whatever lane warped what. The batch
// mixes sensors, repeats one (its sequence rule needs the previous item), and holds a
// duplicate, a NaN model, a bad pose and an item the source could not give.
TEST(GridFuser, BatchOnTwoLanesEqualsSerialFusionInOrder) {
  PolarModel m({-M_PI / 2, M_PI / 180, 181, M_PI / 180}, {0.0, 0.05, 300});
  for (int b = 0; b < 181; ++b) {
    const int hit = 40 + (b * 37) % 250;
    for (int i = 0; i < hit; ++i) m.at(b, i) = -1.1f;
    m.at(b, hit) = 5.5f;
  }
  std::vector<SensorModelSample> samples;
  auto add = [&](const std::string& id, uint64_t seq, double x) {
    SensorModelSample s;
    s.sensor_id = id;
    s.sequence = seq;
    s.stamp_ns = static_cast<int64_t>(seq) * 100'000'000;
    s.T_world_vehicle = {x, -0.3 * x, 0.2 * x};
    s.model = m;
    samples.push_back(std::move(s));
  };
  add("a", 1, 0.0);
  add("b", 1, 1.0);
  add("a", 2, 0.5);
  add("a", 2, 0.5);  // duplicate: rejected because of the item before it
  add("c", 1, -1.0);
  samples.back().model.at(7, 3) = NAN;  // rejected whole
  add("b", 2, 1.7);
  samples.back().T_world_vehicle.x_m = INFINITY;  // rejected before any warp
  add("c", 2, -1.5);
  add("b", 3, 2.2);
  add("a", 3, 0.9);
  add("d", 1, 3.0);
  const size_t missing = 9;  // the source fails for this item: the fuser never sees it

  GridFuserOptions o;
  o.safety_radius_m = 0.8;
  GridFuser serial(o, std::make_unique<CpuWarp>());
  std::vector<std::string> serial_results;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (i == missing) {
      serial_results.push_back("source: no sample");
      continue;
    }
    Status st = serial.fuse(samples[i]);
    serial_results.push_back(st.ok() ? "ok" : st.error().ToString());
  }

  std::vector<std::unique_ptr<WarpBackend>> lanes;
  for (int i = 0; i < 2; ++i) {
    CpuWarpOptions co;
    co.thread_count = 1;
    lanes.push_back(std::make_unique<CpuWarp>(co));
  }
  GridFuser batched(o, std::move(lanes));
  ASSERT_EQ(batched.laneCount(), 2);
  std::vector<std::string> batch_results;
  std::vector<size_t> order;
  // Two batches, so that the second starts from the first's sensor state.
  for (const auto& range : {std::pair<size_t, size_t>{0, 6}, {6, samples.size()}}) {
    const size_t begin = range.first, end = range.second;  // not a structured binding: clang 14 cannot capture one
    batched.fuseBatch(
        end - begin,
        [&](size_t i) -> Expected<const SensorModelSample*> {
          if (begin + i == missing) return MakeError(ErrorKind::kInvalidArgument, "no sample");
          return &samples[begin + i];
        },
        [&](size_t i, const SensorModelSample* s, const Status& st) {
          order.push_back(begin + i);
          if (s == nullptr) {
            EXPECT_FALSE(st.ok());
            batch_results.push_back("source: " + st.error().message);
            return;
          }
          EXPECT_EQ(s, &samples[begin + i]);
          batch_results.push_back(st.ok() ? "ok" : st.error().ToString());
        });
  }
  ASSERT_EQ(order.size(), samples.size());
  for (size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);  // in item order
  EXPECT_EQ(batch_results, serial_results);
  EXPECT_EQ(std::count(serial_results.begin(), serial_results.end(), "ok"), 6);

  EXPECT_EQ(batched.counters().fused, serial.counters().fused);
  EXPECT_EQ(batched.counters().rejected, serial.counters().rejected);
  EXPECT_EQ(batched.counters().cells_updated, serial.counters().cells_updated);
  for (const auto& [id, c] : serial.sensors()) {
    const SensorCounters& b = batched.sensors().at(id);
    EXPECT_EQ(b.fused, c.fused) << id;
    EXPECT_EQ(b.rejected, c.rejected) << id;
    EXPECT_EQ(b.out_of_order, c.out_of_order) << id;
    EXPECT_EQ(b.last_sequence, c.last_sequence) << id;
  }
  ASSERT_EQ(batched.grid().chunkCount(), serial.grid().chunkCount());
  int64_t observed = 0;
  serial.grid().forEachChunk([&](const ChunkKey& key, const WorldGrid::Chunk& c) {
    const WorldGrid::Chunk* got = batched.grid().findChunk(key);
    ASSERT_NE(got, nullptr);
    for (size_t i = 0; i < c.size(); ++i) {
      if (std::isnan(c[i])) {
        ASSERT_TRUE(std::isnan((*got)[i]));
      } else {
        ASSERT_EQ((*got)[i], c[i]) << "chunk " << key.cx << "," << key.cy << " cell " << i;  // bit for bit
        ++observed;
      }
    }
  });
  EXPECT_GT(observed, 20000);
}

TEST(GridFuser, EvictsPublishedChunksFarFromTheVehicleOnly) {
  GridFuser f = MakeFuser();  // 0.5 m cells: a chunk is 32 m
  ASSERT_TRUE(f.fuse(Sample("a", 1, 1.0f)).ok());
  const size_t near_origin = f.grid().chunkCount();
  (void)f.grid().takeDirty();  // published
  SensorModelSample far = Sample("a", 2, 1.0f);
  far.T_world_vehicle = {1000.0, 0.0, 0.0};
  ASSERT_TRUE(f.fuse(far).ok());  // not published yet
  EXPECT_TRUE(f.evictChunksFarFrom(1000.0, 0.0, 100.0, /*min_evictable=*/near_origin + 1).empty());  // amortised
  const auto evicted = f.evictChunksFarFrom(1000.0, 0.0, 100.0);
  EXPECT_EQ(evicted.size(), near_origin);
  EXPECT_TRUE(std::isnan(f.grid().get(4, 0)));
  EXPECT_FLOAT_EQ(f.grid().get(2004, 0), 1.0f);
  // Unpublished chunks are never evicted, even far away, and stay dirty.
  EXPECT_TRUE(f.evictChunksFarFrom(0.0, 0.0, 10.0).empty());
  EXPECT_FALSE(f.grid().takeDirty().empty());
  EXPECT_EQ(f.counters().chunks_evicted, near_origin);
}

// A vehicle driving 56 m east: the window that follows it, read from a fuser that
// evicts chunks behind it, equals the same cells of a fuser that keeps everything.
TEST(GridFuser, MovingVehicleWindowEqualsAFixedBigGrid) {
  GridFuserOptions o;
  o.cell_m = 0.2;
  GridFuser rolling(o, std::make_unique<SamplingWarp>()), fixed(o, std::make_unique<SamplingWarp>());
  RollingWindow window({8.0, 4.0, 5}, o.cell_m);
  size_t max_resident = 0;
  for (int step = 0; step < 80; ++step) {
    SensorModelSample s;
    s.sensor_id = "front";
    s.sequence = static_cast<uint64_t>(step + 1);
    s.T_world_vehicle = {0.7 * step, 0.1 * std::sin(step), 0.05 * step};
    s.T_vehicle_sensor = {1.0, 0.0, 0.0};
    s.model = PolarModel({-M_PI / 2, M_PI / 90, 91, M_PI / 90}, {0.0, 0.2, 40});
    for (int b = 0; b < 91; ++b) {
      const int hit = 20 + (b + step) % 15;
      for (int i = 0; i < hit; ++i) s.model.at(b, i) = -0.4f;
      s.model.at(b, hit) = 2.0f;
    }
    ASSERT_TRUE(rolling.fuse(s).ok());
    ASSERT_TRUE(fixed.fuse(s).ok());
    window.follow(s.T_world_vehicle.x_m, s.T_world_vehicle.y_m);
    (void)rolling.grid().takeDirty();  // published
    // 20 m: beyond the fan's reach (9 m) plus a chunk's half diagonal (9.05 m), so
    // no chunk the sensor can still touch is evicted (docs/fusion.md: the rule).
    rolling.evictChunksFarFrom(s.T_world_vehicle.x_m, s.T_world_vehicle.y_m, 20.0);
    max_resident = std::max(max_resident, rolling.grid().chunkCount());
    const CellBounds& w = window.bounds();
    ASSERT_EQ(RasterizeOccupancy(rolling.grid(), w), RasterizeOccupancy(fixed.grid(), w)) << "step " << step;
    for (int64_t iy = w.min_y; iy < w.max_y; ++iy)
      for (int64_t ix = w.min_x; ix < w.max_x; ++ix) {
        const float a = rolling.grid().get(ix, iy), b = fixed.grid().get(ix, iy);
        ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << ix << "," << iy << " step " << step;
      }
  }
  // Chunks are 12.8 m: at most 4 x 4 chunk centres lie within 20 m of the vehicle.
  EXPECT_LE(max_resident, 16u);
  EXPECT_GT(fixed.grid().chunkCount(), rolling.grid().chunkCount());
}

}  // namespace
}  // namespace tessera
