// The gateway's world map: deltas from fusion's MapDeltaTracker applied to the
// wavelet tree equal a dense clamped WorldGrid; sequencing (duplicates, gaps,
// sessions); rejects leave the map unchanged; readLevel equals brute-force means;
// seeding from absolute grid chunks.
#include "gateway/WorldMap.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "core/MapUpdate.h"
#include "core/WorldGrid.h"

namespace tessera {
namespace {

constexpr int kN = WorldGrid::kChunkCells;
constexpr float kClamp = 7.0f;
constexpr double kCell = 0.05;

// Fusion's side in miniature: a dense clamped grid and the tracker that turns its
// dirty chunks into one MapUpdate.
struct Fusion {
  WorldGrid grid{kCell};
  MapDeltaTracker tracker;
  uint64_t session = 0x1234abcd5678ef01ull, sequence = 0, revision = 0;

  MapUpdate publish() {
    MapUpdate u;
    u.session_id = session;
    u.sequence = ++sequence;
    u.cell_m = kCell;
    u.clamp_log_odds = kClamp;
    for (const ChunkKey& k : grid.takeDirty()) {
      ChunkDelta d;
      if (tracker.diff(k, grid.findChunk(k)->data(), ++revision, d)) u.chunks.push_back(std::move(d));
    }
    return u;
  }
};

// Random fused updates: rectangles of +-l_occ/l_emp-like values, some saturating.
void RandomUpdates(WorldGrid& g, std::mt19937& rng, int count) {
  std::uniform_int_distribution<int> pos(-150, 150), size(1, 40);
  std::uniform_real_distribution<float> val(-3.0f, 3.0f);
  for (int r = 0; r < count; ++r) {
    const int x0 = pos(rng), y0 = pos(rng), w = size(rng), h = size(rng);
    const float v = val(rng);
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) g.add(x, y, v, kClamp);
  }
}

void ExpectEqualToGrid(const WorldMap& m, const WorldGrid& g) {
  int known = 0;
  g.forEachChunk([&](ChunkKey k, const WorldGrid::Chunk& c) {
    for (int y = 0; y < kN; ++y)
      for (int x = 0; x < kN; ++x) {
        const int64_t ix = int64_t{k.cx} * kN + x, iy = int64_t{k.cy} * kN + y;
        const float v = c[static_cast<size_t>(y * kN + x)];
        ASSERT_EQ(m.observed(ix, iy), !std::isnan(v)) << ix << "," << iy;
        if (std::isnan(v)) continue;
        ++known;
        ASSERT_NEAR(m.cell(ix, iy), v, 2e-4f) << ix << "," << iy;
      }
  });
  EXPECT_GT(known, 1000);
}

TEST(WorldMap, RandomFusedDeltasEqualTheDenseClampedGrid) {
  const uint32_t seed = 20261213;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  Fusion f;
  WorldMap m(WorldMapOptions{});
  for (int round = 0; round < 30; ++round) {
    RandomUpdates(f.grid, rng, 20);
    auto r = m.apply(f.publish());
    ASSERT_TRUE(r.ok()) << r.error().ToString();
    EXPECT_EQ(*r, ApplyOutcome::kApplied);
  }
  ExpectEqualToGrid(m, f.grid);
  // The clamp held, and saturated areas pruned rather than grew the tree.
  auto st = m.status();
  EXPECT_EQ(st["map"]["updates_applied"], 30);
  EXPECT_EQ(st["map"]["duplicates"], 0);
  EXPECT_GT(st["map"]["nodes"].get<int>(), 1);
}

TEST(WorldMap, AnObservedZeroIsToldFromUnknown) {
  Fusion f;
  f.grid.add(3, 4, 0.5f, kClamp);
  f.grid.add(3, 4, -0.5f, kClamp);  // observed, exactly 0
  f.grid.add(10, 4, 0.25f, kClamp);
  WorldMap m(WorldMapOptions{});
  MapUpdate u = f.publish();
  ASSERT_EQ(u.chunks.size(), 1u);
  EXPECT_EQ(u.chunks[0].delta[4 * kN + 3], 0.0f);
  EXPECT_TRUE(u.chunks[0].newlyObserved(3, 4));
  ASSERT_TRUE(m.apply(u).ok());
  EXPECT_TRUE(m.observed(3, 4));
  EXPECT_EQ(m.cell(3, 4), 0.0f);
  EXPECT_FALSE(m.observed(4, 4));
  float out[1];
  ASSERT_TRUE(m.readLevel(0, {3, 4, 4, 5}, out).ok());
  EXPECT_EQ(out[0], 0.0f);
  ASSERT_TRUE(m.readLevel(0, {4, 4, 5, 5}, out).ok());
  EXPECT_TRUE(std::isnan(out[0]));
  const CellBounds b = m.bounds();
  EXPECT_EQ(b.min_x, 3);
  EXPECT_EQ(b.max_x, 11);
  EXPECT_EQ(b.min_y, 4);
  EXPECT_EQ(b.max_y, 5);
}

TEST(WorldMap, DuplicatesAreSkippedGapsCountedSessionsSeparate) {
  Fusion f;
  WorldMap m(WorldMapOptions{});
  f.grid.add(1, 1, 1.0f, kClamp);
  const MapUpdate u1 = f.publish();
  f.grid.add(1, 1, 1.0f, kClamp);
  const MapUpdate u2 = f.publish();
  ASSERT_EQ(*m.apply(u1), ApplyOutcome::kApplied);
  ASSERT_EQ(*m.apply(u2), ApplyOutcome::kApplied);
  EXPECT_EQ(*m.apply(u1), ApplyOutcome::kDuplicate);  // a re-delivered history
  EXPECT_EQ(*m.apply(u2), ApplyOutcome::kDuplicate);
  EXPECT_NEAR(m.cell(1, 1), 2.0f, 1e-6f);
  const uint64_t v = m.version();

  // Sequence 3 lost: 4 is applied and the gap reported.
  f.grid.add(1, 1, 1.0f, kClamp);
  (void)f.publish();
  f.grid.add(2, 1, -1.0f, kClamp);
  const MapUpdate u4 = f.publish();
  ASSERT_EQ(*m.apply(u4), ApplyOutcome::kAppliedAfterGap);
  EXPECT_NEAR(m.cell(1, 1), 2.0f, 1e-6f);  // the lost delta is lost
  EXPECT_NEAR(m.cell(2, 1), -1.0f, 1e-6f);
  EXPECT_GT(m.version(), v);

  // A restarted fusion: a new session starts at 1 again.
  Fusion g;
  g.session = 42;
  g.grid.add(1, 1, 0.5f, kClamp);
  ASSERT_EQ(*m.apply(g.publish()), ApplyOutcome::kApplied);
  EXPECT_NEAR(m.cell(1, 1), 2.5f, 1e-6f);

  const auto st = m.status()["map"];
  EXPECT_EQ(st["updates_applied"], 4);
  EXPECT_EQ(st["duplicates"], 2);
  EXPECT_EQ(st["sequence_gaps"], 1);
  EXPECT_EQ(st["updates_lost"], 1);
  EXPECT_EQ(st["sessions"].size(), 2u);
  EXPECT_NE(st["last_error"].get<std::string>().find("1 samples lost"), std::string::npos) << st.dump();
  const auto sessions = m.sessions();
  ASSERT_EQ(sessions.size(), 2u);
  EXPECT_EQ(sessions[0].session_id, 42u);
  EXPECT_EQ(sessions[0].last_sequence, 1u);
  EXPECT_EQ(sessions[1].last_sequence, 4u);
}

TEST(WorldMap, ARejectedSampleLeavesTheMapUnchanged) {
  Fusion f;
  WorldMap m(WorldMapOptions{});
  f.grid.add(5, 5, 2.0f, kClamp);
  ASSERT_TRUE(m.apply(f.publish()).ok());
  const uint64_t v = m.version();
  const auto bytes = m.snapshot().wavelet;

  f.grid.add(6, 5, 2.0f, kClamp);
  f.grid.add(70, 5, 2.0f, kClamp);  // a second chunk
  MapUpdate good = f.publish();
  ASSERT_EQ(good.chunks.size(), 2u);
  auto bad_value = good;
  bad_value.chunks[1].delta[7] = std::nanf("");  // the second chunk is bad: the first must not land
  auto too_big = good;
  too_big.chunks[1].delta[7] = 2.0f * kClamp + 1.0f;
  auto bad_size = good;
  bad_size.chunks[1].delta.resize(100);
  auto bad_key = good;
  bad_key.chunks[1].key.cx = (1 << 23) + 1;
  auto bad_cell = good;
  bad_cell.cell_m = 0.1;
  for (const MapUpdate* u : {&bad_value, &too_big, &bad_size, &bad_key, &bad_cell}) {
    auto r = m.apply(*u);
    ASSERT_FALSE(r.ok());
    EXPECT_FALSE(r.error().message.empty());
  }
  EXPECT_EQ(m.version(), v);
  EXPECT_EQ(m.snapshot().wavelet, bytes);
  EXPECT_EQ(m.status()["map"]["updates_rejected"], 5);
  // The rejected samples did not consume the sequence: the good one still applies.
  EXPECT_EQ(*m.apply(good), ApplyOutcome::kApplied);
  EXPECT_NEAR(m.cell(70, 5), 2.0f, 1e-6f);
}

TEST(WorldMap, ReadLevelIsTheMeanOverObservedCells) {
  std::mt19937 rng(7);
  Fusion f;
  RandomUpdates(f.grid, rng, 40);
  WorldMap m(WorldMapOptions{});
  ASSERT_TRUE(m.apply(f.publish()).ok());
  for (int level : {0, 1, 3, 5}) {
    const int64_t n = int64_t{1} << level;
    const CellBounds blocks{-200 / n - 1, -200 / n - 1, 200 / n + 1, 200 / n + 1};
    const int64_t w = blocks.max_x - blocks.min_x, h = blocks.max_y - blocks.min_y;
    std::vector<float> out(static_cast<size_t>(w * h));
    ASSERT_TRUE(m.readLevel(level, blocks, out.data()).ok());
    for (int64_t jy = blocks.min_y; jy < blocks.max_y; ++jy)
      for (int64_t jx = blocks.min_x; jx < blocks.max_x; ++jx) {
        double sum = 0.0;
        int count = 0;
        for (int64_t iy = jy * n; iy < (jy + 1) * n; ++iy)
          for (int64_t ix = jx * n; ix < (jx + 1) * n; ++ix) {
            const float v = f.grid.get(ix, iy);
            if (std::isnan(v)) continue;
            sum += v;
            ++count;
          }
        const float got = out[static_cast<size_t>((jy - blocks.min_y) * w + (jx - blocks.min_x))];
        if (count == 0) {
          ASSERT_TRUE(std::isnan(got)) << "level " << level << " block " << jx << "," << jy;
        } else {
          ASSERT_NEAR(got, sum / count, 2e-4) << "level " << level << " block " << jx << "," << jy;
        }
      }
  }
  float one;
  EXPECT_FALSE(m.readLevel(41, {0, 0, 1, 1}, &one).ok());
  EXPECT_FALSE(m.readLevel(0, {0, 0, 0, 1}, &one).ok());
}

// Walls first (BlockReduction::kMax): the largest observed log-odds of a block when it
// reaches kWallLogOdds, else the mean; checked against the cells at every level, after
// updates that raise and lower cells, and in a map restored from a snapshot (its
// maxima rebuilt from the tree).
void ExpectWallsFirst(const WorldMap& m, const WorldGrid& g) {
  for (int level : {1, 2, 3, 5, 6, 7, 9}) {
    const int64_t n = int64_t{1} << level;
    const CellBounds blocks{-250 / n - 1, -250 / n - 1, 250 / n + 1, 250 / n + 1};
    const int64_t w = blocks.max_x - blocks.min_x, h = blocks.max_y - blocks.min_y;
    std::vector<float> out(static_cast<size_t>(w * h));
    ASSERT_TRUE(m.readLevel(level, blocks, BlockReduction::kMax, out.data()).ok());
    int walls = 0;
    for (int64_t jy = blocks.min_y; jy < blocks.max_y; ++jy)
      for (int64_t jx = blocks.min_x; jx < blocks.max_x; ++jx) {
        double sum = 0.0;
        int count = 0;
        float biggest = -std::numeric_limits<float>::infinity();
        for (int64_t iy = jy * n; iy < (jy + 1) * n; ++iy)
          for (int64_t ix = jx * n; ix < (jx + 1) * n; ++ix) {
            const float v = g.get(ix, iy);
            if (std::isnan(v)) continue;
            sum += v;
            ++count;
            biggest = std::max(biggest, v);
          }
        const float got = out[static_cast<size_t>((jy - blocks.min_y) * w + (jx - blocks.min_x))];
        if (count == 0) {
          ASSERT_TRUE(std::isnan(got)) << "level " << level << " block " << jx << "," << jy;
          continue;
        }
        // The tree holds cells to 2e-4 (ExpectEqualToGrid); a maximum near the wall
        // threshold may fall either side of it by that much.
        if (std::abs(biggest - kWallLogOdds) < 2e-4f) continue;
        const double want = biggest >= kWallLogOdds ? biggest : sum / count;
        walls += biggest >= kWallLogOdds;
        ASSERT_NEAR(got, want, 2e-4) << "level " << level << " block " << jx << "," << jy;
      }
    EXPECT_GT(walls, 0) << "level " << level;
  }
}

TEST(WorldMap, WallsFirstIsTheMaximumWhereItIsOccupiedElseTheMean) {
  const uint32_t seed = 20261224;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  Fusion f;
  WorldMap m(WorldMapOptions{});
  for (int round = 0; round < 12; ++round) {  // rectangles of either sign: maxima rise and fall
    RandomUpdates(f.grid, rng, 15);
    ASSERT_TRUE(m.apply(f.publish()).ok());
  }
  ExpectWallsFirst(m, f.grid);
  // A wall one cell thick across free space stays a wall at level 5 (32 x 32 cells),
  // where the mean would call it free.
  for (int x = 300; x < 400; ++x)
    for (int y = 300; y < 400; ++y) f.grid.add(x, y, y == 350 ? 3.0f : -2.0f, kClamp);
  ASSERT_TRUE(m.apply(f.publish()).ok());
  float mean = 0.0f, walls = 0.0f;
  ASSERT_TRUE(m.readLevel(5, {10, 10, 11, 11}, BlockReduction::kMean, &mean).ok());  // cells 320..351
  ASSERT_TRUE(m.readLevel(5, {10, 10, 11, 11}, BlockReduction::kMax, &walls).ok());
  EXPECT_LT(mean, 0.0f);
  EXPECT_NEAR(walls, f.grid.get(320, 350), 2e-4);
  // Restored from its snapshot: the same.
  const WorldMapSnapshot s = m.snapshot();
  WorldMap restored(WorldMapOptions{});
  ASSERT_TRUE(restored.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, s.bounds, s.chunk_revisions).ok());
  ExpectWallsFirst(restored, f.grid);
}

TEST(WorldMap, ChangesSinceListsAppliedChunksAndSaysEverythingWhenTooOld) {
  WorldMapOptions o;
  o.change_log_entries = 3;
  WorldMap m(o);
  Fusion f;
  const uint64_t v0 = m.version();
  f.grid.add(1, 1, 1.0f, kClamp);
  ASSERT_TRUE(m.apply(f.publish()).ok());
  MapChanges c = m.changesSince(v0);
  EXPECT_FALSE(c.everything);
  ASSERT_EQ(c.regions.size(), 1u);
  EXPECT_EQ(c.regions[0].min_x, 0);
  EXPECT_EQ(c.regions[0].max_x, 64);
  EXPECT_TRUE(m.changesSince(m.version()).regions.empty());
  for (int i = 0; i < 4; ++i) {
    f.grid.add(100 * i, 1, 1.0f, kClamp);
    ASSERT_TRUE(m.apply(f.publish()).ok());
  }
  EXPECT_TRUE(m.changesSince(v0).everything);
  c = m.changesSince(m.version() - 1);
  EXPECT_FALSE(c.everything);
  EXPECT_EQ(c.regions.size(), 1u);
}

TEST(WorldMap, SeedingFromAbsoluteChunksThenDeltasSkipsWhatTheSeedHolds) {
  // Fusion has run a while: the gateway missed the early deltas (history too short)
  // and gets the absolute chunks plus the recent deltas, in either order.
  std::mt19937 rng(11);
  Fusion f;
  std::vector<MapUpdate> history;
  for (int i = 0; i < 5; ++i) {
    RandomUpdates(f.grid, rng, 10);
    history.push_back(f.publish());
  }
  WorldMap m(WorldMapOptions{}, SeedMode::kFromGrid);
  // Deltas 4 and 5 arrive first (the history kept), then the absolute chunks.
  ASSERT_TRUE(m.apply(history[3]).ok());
  ASSERT_TRUE(m.apply(history[4]).ok());
  f.grid.forEachChunk([&](ChunkKey k, const WorldGrid::Chunk& c) {
    // The grid's revision of each chunk is the one of its last delta.
    uint64_t rev = 0;
    for (const auto& u : history)
      for (const auto& d : u.chunks)
        if (d.key == k) rev = d.revision;
    m.seedChunk(k, rev, c.data());
  });
  ExpectEqualToGrid(m, f.grid);
  // A live delta after the seed is applied once; its re-delivery is a duplicate.
  RandomUpdates(f.grid, rng, 10);
  const MapUpdate live = f.publish();
  ASSERT_EQ(*m.apply(live), ApplyOutcome::kApplied);
  ASSERT_EQ(*m.apply(live), ApplyOutcome::kDuplicate);
  ExpectEqualToGrid(m, f.grid);
  // The absolute chunk of the same publication is then not applied again: the chunk's
  // deltas chain from the seed, so the map holds exactly those values.
  for (const ChunkDelta& d : live.chunks) EXPECT_FALSE(m.seedChunk(d.key, d.revision, f.grid.findChunk(d.key)->data()));
  // An absolute chunk older than the map's delta is ignored.
  const ChunkKey k = live.chunks.at(0).key;
  std::vector<float> zeros(ChunkDelta::kCells, 0.0f);
  EXPECT_FALSE(m.seedChunk(k, live.chunks[0].revision - 1, zeros.data()));
  ExpectEqualToGrid(m, f.grid);
  EXPECT_EQ(m.status()["map"]["late_joins"], 1);

  // Another fusion session ends seeding: its absolute chunks know less than the map.
  Fusion g;
  g.session = 99;
  g.grid.add(0, 0, 0.5f, kClamp);
  ASSERT_TRUE(m.apply(g.publish()).ok());
  EXPECT_FALSE(m.seeding());
  EXPECT_FALSE(m.seedChunk(k, 1000000, zeros.data()));
}

// The world map keeps all evidence ever fused; fusion's window forgets. A chunk fusion
// evicted and sees again is published from unknown (previous revision 0) with its
// absolute values beside: its new evidence adds onto what the map held, in every cell
// alike and clamped, whether fusion observed the cell in the chunk's first new
// publication or later, and the absolute chunks (fusion's fresh values) replace none.
TEST(WorldMap, AChunkFusionEvictedAndSawAgainAddsItsNewEvidenceToEveryCell) {
  Fusion f;
  WorldMap m(WorldMapOptions{}, SeedMode::kFromGrid);
  const auto publish = [&] {
    const MapUpdate u = f.publish();
    ASSERT_TRUE(m.apply(u).ok());
    for (const ChunkDelta& d : u.chunks) m.seedChunk(d.key, d.revision, f.grid.findChunk(d.key)->data());
  };
  const auto add = [&](int x0, int x1, float v) {
    for (int x = x0; x < x1; ++x) f.grid.add(x, 5, v, kClamp);
  };
  add(0, 10, 2.0f);    // A: seen again in the first new publication
  add(10, 20, -1.0f);  // B: seen again only later
  add(20, 30, 6.0f);   // C: its sum saturates
  publish();
  // Evicted: gone from fusion's grid and its published history.
  f.grid = WorldGrid{kCell};
  f.tracker.forget({0, 0});
  add(0, 10, 1.5f);
  add(20, 30, 3.0f);
  add(30, 40, 0.7f);  // D: new to the map
  publish();
  add(0, 10, 1.0f);
  add(10, 20, 0.5f);
  publish();
  for (int x = 0; x < 40; ++x) {
    const float want = x < 10 ? 2.0f + 1.5f + 1.0f : x < 20 ? -1.0f + 0.5f : x < 30 ? kClamp : 0.7f;
    EXPECT_NEAR(m.cell(x, 5), want, 1e-5f) << x;
    EXPECT_TRUE(m.observed(x, 5)) << x;
  }
  EXPECT_FALSE(m.observed(40, 5));
}

// The same when fusion's absolute chunk of the chunk seen again comes before its
// delta (tessera/grid and tessera/map_update are separate topics): it is unknown where
// the map has observed, so it replaces nothing, and the delta then adds.
TEST(WorldMap, AnAbsoluteChunkOfAChunkSeenAgainBeforeItsDeltaReplacesNothing) {
  Fusion f;
  WorldMap m(WorldMapOptions{}, SeedMode::kFromGrid);
  for (int x = 0; x < 20; ++x) f.grid.add(x, 5, 2.0f, kClamp);
  ASSERT_TRUE(m.apply(f.publish()).ok());
  f.grid = WorldGrid{kCell};
  f.tracker.forget({0, 0});
  for (int x = 0; x < 10; ++x) f.grid.add(x, 5, 1.5f, kClamp);
  const MapUpdate again = f.publish();
  ASSERT_EQ(again.chunks.size(), 1u);
  EXPECT_FALSE(m.seedChunk({0, 0}, again.chunks[0].revision, f.grid.findChunk({0, 0})->data()));
  EXPECT_NEAR(m.cell(3, 5), 2.0f, 1e-6f);
  ASSERT_EQ(*m.apply(again), ApplyOutcome::kApplied);
  EXPECT_NEAR(m.cell(3, 5), 3.5f, 1e-5f);
  EXPECT_NEAR(m.cell(15, 5), 2.0f, 1e-5f);
  EXPECT_EQ(m.status()["map"]["chunks_skipped_as_seeded"], 0);
}

// A tree churned by pruning holds freed slots: the writer compacts it, at most once
// per compact_interval_writes writes (never per delta), and no cell's value or
// observed flag moves, bit for bit, against a twin that never compacts.
TEST(WorldMap, TheWriterCompactsAChurnedTreeAtABoundedRateChangingNoCell) {
  WorldMapOptions o;
  o.compact_interval_writes = 8;
  WorldMapOptions never = o;
  never.compact_interval_writes = std::numeric_limits<uint64_t>::max();
  WorldMap m(o), twin(never);
  Fusion f;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> noise(-3.0f, 3.0f);
  const auto same = [&] {
    for (int64_t y = -70; y < 200; ++y)
      for (int64_t x = -70; x < 200; ++x) {
        ASSERT_EQ(std::bit_cast<uint32_t>(m.cell(x, y)), std::bit_cast<uint32_t>(twin.cell(x, y))) << x << "," << y;
        ASSERT_EQ(m.observed(x, y), twin.observed(x, y)) << x << "," << y;
      }
  };
  const auto compactions = [&] { return m.status()["map"]["compactions"].get<uint64_t>(); };
  for (int write = 1; write <= 24; ++write) {
    // Noise, then all saturated (pruned away), and again: the pools fill with freed slots.
    for (int y = -64; y < 192; ++y)
      for (int x = -64; x < 192; ++x) f.grid.add(x, y, write % 2 ? noise(rng) : 2.0f * kClamp, kClamp);
    const MapUpdate u = f.publish();
    ASSERT_TRUE(m.apply(u).ok());
    ASSERT_TRUE(twin.apply(u).ok());
    EXPECT_EQ(compactions(), static_cast<uint64_t>(write / 8)) << write;
    if (write % 8 == 0) {
      EXPECT_LT(m.bytesUsed(), twin.bytesUsed()) << write;
      EXPECT_EQ(m.nodeCount(), twin.nodeCount());
      same();
    }
  }
  EXPECT_EQ(twin.status()["map"]["compactions"], 0);
  EXPECT_GT(m.status()["map"]["compaction_bytes_freed"].get<uint64_t>(), 0u);
  EXPECT_EQ(m.version(), twin.version());
  same();
}

TEST(WorldMap, SeedingIsOffUnlessAsked) {
  WorldMap m(WorldMapOptions{});
  std::vector<float> v(ChunkDelta::kCells, 1.0f);
  EXPECT_FALSE(m.seedChunk({0, 0}, 1, v.data()));
  EXPECT_FALSE(m.observed(0, 0));
  EXPECT_EQ(m.status()["map"]["grid_chunks_ignored"], 1);
}

TEST(WorldMap, RestoreChecksCellSizeAndBounds) {
  Fusion f;
  f.grid.add(10, 20, 1.0f, kClamp);
  f.grid.add(-300, 5, 1.0f, kClamp);
  WorldMap a(WorldMapOptions{});
  ASSERT_TRUE(a.apply(f.publish()).ok());
  const WorldMapSnapshot s = a.snapshot();
  auto map = WaveletMap::Deserialize(s.wavelet);
  ASSERT_TRUE(map.ok());

  WorldMap b(WorldMapOptions{}, SeedMode::kFromGrid);
  EXPECT_FALSE(b.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, {0, 0, 5, 5}, s.chunk_revisions).ok());  // misses cells
  EXPECT_FALSE(b.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, {}, s.chunk_revisions).ok());
  WorldMapOptions other;
  other.cell_m = 0.1;
  WorldMap c(other);
  EXPECT_FALSE(c.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, s.bounds, s.chunk_revisions).ok());
  ASSERT_TRUE(b.restore(std::move(*map), s.sessions, s.bounds, s.chunk_revisions).ok());
  EXPECT_FALSE(b.seeding());
  EXPECT_EQ(s.chunk_revisions.tracking, RevisionTracking::kOff);  // `a` never seeded
  EXPECT_NEAR(b.cell(10, 20), 1.0f, 1e-6f);
  EXPECT_EQ(b.bounds().min_x, -300);
  // The saved sequence is known: its re-delivery is a duplicate.
  f.sequence = 0;
  f.grid.add(10, 20, 1.0f, kClamp);
  EXPECT_EQ(*b.apply(f.publish()), ApplyOutcome::kDuplicate);
}

// The regression behind it (a gateway SIGKILLed and restarted from its file applied
// some deltas twice, CrashRestartTest): a seeding map takes a chunk's absolute values
// from tessera/grid before the delta of the same revision arrives on
// tessera/map_update, so a save then holds that chunk ahead of its session's last
// applied sequence. The restored map must skip that delta as the live one does, and
// end in the same state as a gateway that was never restarted.
TEST(WorldMap, ARestoredSeedingMapSkipsTheDeltasItsSeededChunksAlreadyHold) {
  std::mt19937 rng(23);
  Fusion f;
  RandomUpdates(f.grid, rng, 10);
  const MapUpdate first = f.publish();
  RandomUpdates(f.grid, rng, 10);
  const MapUpdate second = f.publish();  // its chunks' absolute values go out with it
  ASSERT_FALSE(second.chunks.empty());

  WorldMap live(WorldMapOptions{}, SeedMode::kFromGrid);
  ASSERT_TRUE(live.apply(first).ok());
  for (const ChunkDelta& d : second.chunks) ASSERT_TRUE(live.seedChunk(d.key, d.revision, f.grid.findChunk(d.key)->data()));
  const WorldMapSnapshot saved = live.snapshot();  // the save before `second` arrived
  ASSERT_EQ(saved.sessions.size(), 1u);
  EXPECT_EQ(saved.sessions[0].last_sequence, 1u);
  EXPECT_EQ(saved.chunk_revisions.tracking, RevisionTracking::kTracking);
  EXPECT_EQ(saved.chunk_revisions.session_id, f.session);
  EXPECT_FALSE(saved.chunk_revisions.revisions.empty());

  WorldMap restored(WorldMapOptions{}, SeedMode::kFromGrid);
  auto map = WaveletMap::Deserialize(saved.wavelet);
  ASSERT_TRUE(map.ok());
  ASSERT_TRUE(restored.restore(std::move(*map), saved.sessions, saved.bounds, saved.chunk_revisions).ok());
  EXPECT_FALSE(restored.seeding());  // no more absolute chunks after a restore
  EXPECT_EQ(restored.status()["map"]["revision_tracking"], true);

  // Fusion's history re-delivers `second` to the restored map, then both go on.
  RandomUpdates(f.grid, rng, 10);
  const MapUpdate third = f.publish();
  for (WorldMap* m : {&live, &restored}) {
    ASSERT_EQ(*m->apply(second), ApplyOutcome::kApplied);  // new to the session: its chunks are skipped
    ASSERT_EQ(*m->apply(third), ApplyOutcome::kApplied);
    ExpectEqualToGrid(*m, f.grid);
  }
  EXPECT_EQ(restored.status()["map"]["chunks_skipped_as_seeded"], second.chunks.size());

  // Another session ends the tracking, here as in the live map.
  Fusion g;
  g.session = 99;
  g.grid.add(0, 0, 0.5f, kClamp);
  ASSERT_TRUE(restored.apply(g.publish()).ok());
  EXPECT_EQ(restored.status()["map"]["revision_tracking"], false);
  EXPECT_EQ(restored.snapshot().chunk_revisions.tracking, RevisionTracking::kOff);
}

TEST(WorldMap, RestoreRefusesRevisionsWithoutTrackingAndChunksOutOfReach) {
  WorldMap a(WorldMapOptions{});
  const WorldMapSnapshot s = a.snapshot();
  ChunkRevisions stray;
  stray.revisions.emplace_back(ChunkKey{1, 2}, 3);  // tracking off
  EXPECT_FALSE(a.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, s.bounds, stray).ok());
  ChunkRevisions far;
  far.tracking = RevisionTracking::kTracking;
  far.revisions.emplace_back(ChunkKey{1 << 24, 0}, 3);
  EXPECT_FALSE(a.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, s.bounds, far).ok());
  ChunkRevisions fine;
  fine.tracking = RevisionTracking::kTracking;
  fine.revisions.emplace_back(ChunkKey{1, 2}, 3);
  EXPECT_TRUE(a.restore(*WaveletMap::Deserialize(s.wavelet), s.sessions, s.bounds, fine).ok());
}

}  // namespace
}  // namespace tessera

namespace tessera {
namespace {

// A cell size the wavelet tree inside refuses is refused by the options, not
// stopped on in the constructor.
TEST(WorldMapOptions, RefuseWhatTheTreeRefuses) {
  for (double cell_m : {1e-9, 1e6, 1e300, 0.0, -0.05}) {
    WorldMapOptions o;
    o.cell_m = cell_m;
    EXPECT_FALSE(o.validate().ok()) << cell_m;
  }
  EXPECT_TRUE(WorldMapOptions{}.validate().ok());
  for (double f : {0.0, 1.0, -0.5, std::nan("")}) {
    WorldMapOptions o;
    o.compact_slack_fraction = f;
    EXPECT_FALSE(o.validate().ok()) << f;
  }
  WorldMapOptions o;
  o.compact_interval_writes = 0;
  EXPECT_FALSE(o.validate().ok());
}

}  // namespace
}  // namespace tessera
