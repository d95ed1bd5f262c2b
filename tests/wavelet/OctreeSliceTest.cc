#include "wavelet/OctreeSlice.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "wavelet/FusedRoom.h"

namespace tessera {
namespace {

using namespace tessera::testing;

WaveletOctree MakeOctree() {
  WaveletOctreeOptions o;
  o.voxel_m = 0.1;
  return WaveletOctree(o);
}

OctreeSliceOptions Band(double min_m, double max_m, float threshold = 0.0f) {
  OctreeSliceOptions o;
  o.slice_min_m = min_m;
  o.slice_max_m = max_m;
  o.occupied_threshold_log_odds = threshold;
  return o;
}

int64_t KnownCells(const WorldGrid& g) {
  int64_t n = 0;
  g.forEachChunk([&](const ChunkKey&, const WorldGrid::Chunk& c) {
    for (const float v : c) n += std::isnan(v) ? 0 : 1;
  });
  return n;
}

// --- Hand-built octrees ---------------------------------------------------------------

TEST(OctreeSliceTest, SingleOccupiedVoxelInAndOutOfTheBand) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({3, 4, 5}, 2.0f).ok());  // z in [0.5, 0.6)
  auto in = SliceToGrid(t, Band(0.4, 0.7));
  ASSERT_TRUE(in.ok()) << in.error().ToString();
  EXPECT_DOUBLE_EQ(in->grid.cellSize(), 0.1);
  EXPECT_EQ(in->min_voxel_z, 4);
  EXPECT_EQ(in->max_voxel_z, 7);
  EXPECT_NEAR(in->grid.get(3, 4), 2.0f, 1e-6);
  EXPECT_EQ(KnownCells(in->grid), 1);
  EXPECT_EQ(in->occupied_columns, 1);
  EXPECT_EQ(in->free_columns, 0);
  EXPECT_EQ(in->grid.takeDirty().size(), in->grid.chunkCount());

  auto above = SliceToGrid(t, Band(0.7, 1.2));
  ASSERT_TRUE(above.ok());
  EXPECT_EQ(above->grid.chunkCount(), 0u);
  EXPECT_TRUE(std::isnan(above->grid.get(3, 4)));
  EXPECT_EQ(above->occupied_columns + above->free_columns, 0);
}

TEST(OctreeSliceTest, BandEdgesOnVoxelFacesTakeNoVoxelBeyondThem) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({3, 4, 5}, 2.0f).ok());  // z in [0.5, 0.6)
  ASSERT_TRUE(t.addDelta({-1, -2, -1}, 1.0f).ok());  // z in [-0.1, 0)
  struct Case {
    double min_m, max_m;
    bool has_voxel_5;
  };
  const Case cases[] = {
      {0.0, 0.5, false},        // ends on the voxel's lower face (0.5 / 0.1 is not exactly 5)
      {0.6, 0.9, false},        // starts on its upper face
      {0.5, 0.6, true},         // exactly the voxel
      {0.3, 0.5000001, true},   // just past the face
      {0.5999999, 0.9, true},   // just below the upper face
      {0.55, 0.56, true},       // inside the voxel
  };
  for (const Case& c : cases) {
    auto s = SliceToGrid(t, Band(c.min_m, c.max_m));
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(!std::isnan(s->grid.get(3, 4)), c.has_voxel_5) << "[" << c.min_m << ", " << c.max_m << ")";
  }
  auto exact = SliceToGrid(t, Band(0.5, 0.6));
  ASSERT_TRUE(exact.ok());
  EXPECT_EQ(exact->min_voxel_z, 5);
  EXPECT_EQ(exact->max_voxel_z, 6);
  // Below the origin (floor, not truncation): [-0.1, 0) is voxel -1 alone.
  auto below = SliceToGrid(t, Band(-0.1, 0.0));
  ASSERT_TRUE(below.ok());
  EXPECT_EQ(below->min_voxel_z, -1);
  EXPECT_EQ(below->max_voxel_z, 0);
  EXPECT_NEAR(below->grid.get(-1, -2), 1.0f, 1e-6);
  EXPECT_EQ(KnownCells(below->grid), 1);
}

TEST(OctreeSliceTest, FreeColumnTakesItsLargestObservedValue) {
  WaveletOctree t = MakeOctree();
  for (int z = 2; z <= 6; ++z) ASSERT_TRUE(t.addDelta({1, 1, z}, -0.4f).ok());
  ASSERT_TRUE(t.addDelta({1, 1, 4}, 0.3f).ok());  // -0.1: the largest of the column
  ASSERT_TRUE(t.addDelta({1, 1, 8}, 3.0f).ok());  // occupied, above the band
  ASSERT_TRUE(t.addDelta({1, 1, 0}, 3.0f).ok());  // occupied, below the band
  auto s = SliceToGrid(t, Band(0.2, 0.7));
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->grid.get(1, 1), -0.1f, 1e-6);
  EXPECT_EQ(s->free_columns, 1);
  EXPECT_EQ(s->occupied_columns, 0);
  // The occupied voxel above joins the band: the column is occupied at its value.
  auto taller = SliceToGrid(t, Band(0.2, 0.9));
  ASSERT_TRUE(taller.ok());
  EXPECT_NEAR(taller->grid.get(1, 1), 3.0f, 1e-6);
  EXPECT_EQ(taller->occupied_columns, 1);
}

TEST(OctreeSliceTest, ThresholdDecidesOccupiedAndValueStaysTheMaximum) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({2, 2, 3}, 0.3f).ok());
  ASSERT_TRUE(t.addDelta({2, 2, 4}, -1.0f).ok());
  auto p = SliceToGrid(t, Band(0.3, 0.5));
  auto q = SliceToGrid(t, Band(0.3, 0.5, 0.5f));
  ASSERT_TRUE(p.ok() && q.ok());
  EXPECT_EQ(p->occupied_columns, 1);
  EXPECT_EQ(q->occupied_columns, 0);
  EXPECT_EQ(q->free_columns, 1);
  EXPECT_NEAR(p->grid.get(2, 2), 0.3f, 1e-6);
  EXPECT_NEAR(q->grid.get(2, 2), 0.3f, 1e-6);
}

TEST(OctreeSliceTest, UnknownColumnIsNotObservedZero) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({5, 5, 9}, -0.4f).ok());  // observed above the band only
  ASSERT_TRUE(t.addDelta({6, 5, 3}, 1.0f).ok());   // observed, log-odds back to 0
  ASSERT_TRUE(t.addDelta({6, 5, 3}, -1.0f).ok());
  ASSERT_EQ(t.voxel({6, 5, 3}).state, VoxelState::kObserved);
  auto s = SliceToGrid(t, Band(0.2, 0.8));
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(std::isnan(s->grid.get(5, 5)));
  EXPECT_FALSE(std::isnan(s->grid.get(6, 5)));
  EXPECT_NEAR(s->grid.get(6, 5), 0.0f, 1e-6);
  EXPECT_EQ(s->free_columns, 1);  // 0 is not above the threshold 0
  EXPECT_EQ(s->occupied_columns, 0);
}

// A wholly free 32^3 block with one occupied voxel: the walk meets the blocks of the
// occupied voxel's path, not the band's 32^3 voxels.
TEST(OctreeSliceTest, WalkVisitsBlocksNotVoxels) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addBlock({5, 0, 0, 0}, -0.4f).ok());
  ASSERT_TRUE(t.addDelta({3, 3, 3}, 2.0f).ok());
  auto s = SliceToGrid(t, Band(0.0, 3.2));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->free_columns, 32 * 32 - 1);
  EXPECT_EQ(s->occupied_columns, 1);
  EXPECT_NEAR(s->grid.get(3, 3), 1.6f, 1e-5);
  EXPECT_NEAR(s->grid.get(31, 0), -0.4f, 1e-5);
  EXPECT_TRUE(std::isnan(s->grid.get(32, 0)));
  // Levels 4..1: 7 siblings each beside the path, then the 8 voxels of the level-1 block.
  EXPECT_EQ(s->blocks_visited, 4 * 7 + 8);
  // A thin band: the voxel's z is outside, its column free.
  auto thin = SliceToGrid(t, Band(0.05, 0.15));
  ASSERT_TRUE(thin.ok());
  EXPECT_EQ(thin->free_columns, 32 * 32);
  EXPECT_NEAR(thin->grid.get(3, 3), -0.4f, 1e-5);
  EXPECT_LT(thin->blocks_visited, s->blocks_visited);
}

TEST(OctreeSliceTest, BandOutsideTheOctreeIsEmpty) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 1.0f).ok());
  auto s = SliceToGrid(t, Band(1000.0, 1001.0));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->grid.chunkCount(), 0u);
  EXPECT_EQ(s->min_voxel_z, s->max_voxel_z);
}

TEST(OctreeSliceTest, BadOptionsAreRefused) {
  WaveletOctree t = MakeOctree();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    OctreeSliceOptions o;
    const char* word;
  };
  OctreeSliceOptions few_cells = Band(0.0, 1.0);
  few_cells.max_cells = 100;
  const Case cases[] = {
      {Band(1.0, 1.0), "below slice_max_m"},
      {Band(1.2, 1.0), "below slice_max_m"},
      {Band(nan, 1.0), "finite"},
      {Band(0.0, inf), "finite"},
      {Band(-2e6, 1.0), "1e6"},
      {Band(0.0, 1.0, std::numeric_limits<float>::quiet_NaN()), "occupied_threshold_log_odds"},
      {few_cells, "max_cells"},
  };
  for (const Case& c : cases) {
    EXPECT_FALSE(c.o.validate().ok());
    auto s = SliceToGrid(t, c.o);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(s.error().message.find(c.word), std::string::npos) << s.error().message;
  }
  EXPECT_TRUE(OctreeSliceOptions{}.validate().ok());
}

TEST(OctreeSliceTest, SliceLargerThanMaxCellsIsRefused) {
  WaveletOctree t = MakeOctree();
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 1.0f).ok());
  ASSERT_TRUE(t.addDelta({100, 0, 0}, 1.0f).ok());  // another chunk
  OctreeSliceOptions o = Band(0.0, 0.1);
  o.max_cells = WorldGrid::kChunkCells * WorldGrid::kChunkCells;
  auto s = SliceToGrid(t, o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kOutOfRange);
  o.max_cells *= 2;
  EXPECT_TRUE(SliceToGrid(t, o).ok());
}

// --- The room -------------------------------------------------------------------------

// The room's walls (RoomBox: x = +-1.95, y = +-1.45) lie mid-voxel in voxels x = -20, 19
// and y = -15, 14; its columns are x in [-20, 19], y in [-15, 14].
bool OnWallRing(int64_t x, int64_t y) {
  const bool in = x >= -20 && x <= 19 && y >= -15 && y <= 14;
  return in && (x == -20 || x == 19 || y == -15 || y == 14);
}
bool StrictlyInside(int64_t x, int64_t y) { return x > -20 && x < 19 && y > -15 && y < 14; }

TEST(OctreeSliceTest, RoomAtWallHeightWallsOccupiedInteriorFreeOutsideUnknown) {
  const WaveletOctree t = FuseRoom();
  ASSERT_GT(t.observedCount(), 0);
  const OctreeSliceOptions o = Band(1.0, 1.4);  // voxels z 10..13, about the level views' 1.2 m
  auto s = SliceToGrid(t, o);
  ASSERT_TRUE(s.ok()) << s.error().ToString();
  EXPECT_EQ(s->min_voxel_z, 10);
  EXPECT_EQ(s->max_voxel_z, 14);

  // 1. Cell for cell, the slice equals the rule applied to every voxel of the band read
  // one by one (voxel()), over [-32, 32)^2, and the grid holds nothing beyond that square.
  int64_t compared = 0, known = 0;
  for (int64_t y = -32; y < 32; ++y)
    for (int64_t x = -32; x < 32; ++x) {
      float ref = WorldGrid::kUnknown;
      for (int64_t z = 10; z < 14; ++z) {
        const VoxelRead r = t.voxel({x, y, z});
        if (r.state == VoxelState::kObserved && !(ref >= r.log_odds)) ref = r.log_odds;
      }
      const float got = s->grid.get(x, y);
      ++compared;
      ASSERT_EQ(std::isnan(got), std::isnan(ref)) << x << " " << y;
      if (!std::isnan(ref)) {
        ++known;
        EXPECT_NEAR(got, ref, 1e-5) << x << " " << y;
      }
    }
  EXPECT_EQ(KnownCells(s->grid), known);

  // 2. The room's map: outside the walls unknown, occupied only on the wall ring, the
  // observed interior free.
  int64_t occupied = 0, interior_free = 0;
  for (int64_t y = -32; y < 32; ++y)
    for (int64_t x = -32; x < 32; ++x) {
      const float v = s->grid.get(x, y);
      if (std::isnan(v)) continue;
      EXPECT_TRUE(OnWallRing(x, y) || StrictlyInside(x, y)) << "observed outside the room at " << x << " " << y;
      if (v > 0.0f) {
        ++occupied;
        EXPECT_TRUE(OnWallRing(x, y)) << "occupied off the walls at " << x << " " << y;
      }
      if (StrictlyInside(x, y)) {
        EXPECT_LE(v, 0.0f) << "interior not free at " << x << " " << y;
        interior_free += v <= 0.0f ? 1 : 0;
      }
    }
  EXPECT_EQ(occupied, s->occupied_columns);

  // 3. What each level view must have seen: its wall's columns within 1.1 m (x walls) or
  // 0.8 m (y walls) of its axis occupied (the field of view reaches 1.3 and 0.95 m), and
  // the interior in a wedge of half-angle atan(0.5) from 0.7 m to 0.35 m before the wall
  // free (rays start 0.5 m out).
  int64_t wall_checked = 0, wedge_checked = 0;
  for (int64_t i = -11; i <= 10; ++i) {
    EXPECT_GT(s->grid.get(19, i), 0.0f) << i;
    EXPECT_GT(s->grid.get(-20, i), 0.0f) << i;
    wall_checked += 2;
  }
  for (int64_t i = -8; i <= 7; ++i) {
    EXPECT_GT(s->grid.get(i, 14), 0.0f) << i;
    EXPECT_GT(s->grid.get(i, -15), 0.0f) << i;
    wall_checked += 2;
  }
  for (int64_t y = -15; y <= 14; ++y)
    for (int64_t x = -20; x <= 19; ++x) {
      const double cx = (x + 0.5) * 0.1, cy = (y + 0.5) * 0.1;
      const bool along_x = std::abs(cx) >= 0.7 && std::abs(cx) <= 1.6 && std::abs(cy) <= 0.5 * std::abs(cx);
      const bool along_y = std::abs(cy) >= 0.7 && std::abs(cy) <= 1.1 && std::abs(cx) <= 0.5 * std::abs(cy);
      if (!along_x && !along_y) continue;
      const float v = s->grid.get(x, y);
      EXPECT_FALSE(std::isnan(v)) << x << " " << y;
      EXPECT_LT(v, 0.0f) << x << " " << y;
      ++wedge_checked;
    }
  std::printf("room slice [1.0, 1.4) m: %lld columns compared with the voxel-by-voxel rule, %lld known, %lld occupied "
              "(ring has 136), %lld interior free, %lld wall and %lld wedge columns checked, %lld blocks walked "
              "(band voxels in the room: %d)\n",
              static_cast<long long>(compared), static_cast<long long>(known), static_cast<long long>(occupied),
              static_cast<long long>(interior_free), static_cast<long long>(wall_checked),
              static_cast<long long>(wedge_checked), static_cast<long long>(s->blocks_visited), 40 * 30 * 4);
}

}  // namespace
}  // namespace tessera
