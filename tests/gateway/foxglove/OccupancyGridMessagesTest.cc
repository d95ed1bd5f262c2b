// The map as ROS 2 messages for the Foxglove channels (gateway/foxglove/
// OccupancyGridMessages.h): the export's trinary classes, ROS's row order, the
// CDR bytes stated byte by byte, update rectangles, the level chosen for a cap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "gateway/MapExport.h"
#include "gateway/WorldGridMapSource.h"
#include "gateway/foxglove/OccupancyGridMessages.h"

namespace tessera::foxglove {
namespace {

constexpr float kClamp = 10.0f;

std::string Bytes(std::initializer_list<int> b) {
  std::string s;
  for (int v : b) s += static_cast<char>(v);
  return s;
}

std::string Hex(const std::string& s) {
  static const char* d = "0123456789abcdef";
  std::string out;
  for (unsigned char c : s) {
    out += d[c >> 4];
    out += d[c & 15];
    out += ' ';
  }
  return out;
}

TEST(OccupancyGridMessages, ValuesAreTheExportsTrinaryClasses) {
  EXPECT_EQ(OccupancyOf(-3.0f), 0);
  EXPECT_EQ(OccupancyOf(3.0f), 100);
  EXPECT_EQ(OccupancyOf(0.0f), -1);  // observed, p = 0.5: unknown, as map_server reads the pgm's 205
  EXPECT_EQ(OccupancyOf(std::nanf("")), -1);
  for (float l = -8.0f; l <= 8.0f; l += 0.01f) {
    const uint8_t px = PgmPixelOf(l);
    const int8_t want = px == kPgmOccupied ? 100 : px == kPgmFree ? 0 : -1;
    ASSERT_EQ(OccupancyOf(l), want) << l;
  }
}

// Two cells west to east, free then occupied: every byte of the CDR, stated.
TEST(OccupancyGridMessages, OccupancyGridCdrBytes) {
  WorldGridMapSource src(0.05);
  src.add(-1, 0, -3.0f, kClamp);
  src.add(0, 0, 3.0f, kClamp);
  auto plan = PlanOccupancyGrid(src, 1000);
  ASSERT_TRUE(plan.ok()) << plan.error().ToString();
  auto cdr = OccupancyGridCdr(src, *plan, Ros2Time{1, 2}, "map");
  ASSERT_TRUE(cdr.ok()) << cdr.error().ToString();
  const std::string zero8(8, '\0');
  const std::string want =
      Bytes({0x00, 0x01, 0x00, 0x00}) +                          // encapsulation: CDR little endian
      Bytes({1, 0, 0, 0, 2, 0, 0, 0}) +                          // header.stamp 1 s 2 ns
      Bytes({4, 0, 0, 0, 'm', 'a', 'p', 0}) +                    // header.frame_id, NUL included
      Bytes({1, 0, 0, 0, 2, 0, 0, 0}) +                          // info.map_load_time
      Bytes({0xcd, 0xcc, 0x4c, 0x3d}) +                          // resolution 0.05f
      Bytes({2, 0, 0, 0, 1, 0, 0, 0}) +                          // width 2, height 1
      Bytes({0, 0, 0, 0}) +                                      // padding to 8 for the doubles
      Bytes({0x9a, 0x99, 0x99, 0x99, 0x99, 0x99, 0xa9, 0xbf}) +  // origin.position.x -0.05
      zero8 + zero8 +                                            // y 0, z 0
      zero8 + zero8 + zero8 +                                    // orientation x, y, z
      Bytes({0, 0, 0, 0, 0, 0, 0xf0, 0x3f}) +                    // w 1
      Bytes({2, 0, 0, 0, 0, 100});                               // data: free, occupied
  EXPECT_EQ(Hex(*cdr), Hex(want));
}

// ROS's rows: row 0 is the southmost, the pgm's last row.
TEST(OccupancyGridMessages, RowZeroIsSouth) {
  WorldGridMapSource src(0.1);
  src.add(0, 0, 3.0f, kClamp);   // south: occupied
  src.add(0, 1, -3.0f, kClamp);  // north: free
  auto plan = PlanOccupancyGrid(src, 1000);
  ASSERT_TRUE(plan.ok());
  auto cells = ReadOccupancy(src, *plan, plan->blocks);
  ASSERT_TRUE(cells.ok());
  EXPECT_EQ(*cells, (std::vector<int8_t>{100, 0}));
  auto pgm = MapPgm(src, *plan);
  ASSERT_TRUE(pgm.ok());
  EXPECT_EQ(static_cast<uint8_t>(pgm->at(pgm->size() - 2)), kPgmFree);      // pgm row 0: north
  EXPECT_EQ(static_cast<uint8_t>(pgm->at(pgm->size() - 1)), kPgmOccupied);  // last row: south
}

TEST(OccupancyGridMessages, OccupancyGridUpdateCdrBytes) {
  WorldGridMapSource src(0.05);
  src.add(-1, 0, -3.0f, kClamp);
  src.add(0, 0, 3.0f, kClamp);
  auto plan = PlanOccupancyGrid(src, 1000);
  ASSERT_TRUE(plan.ok());
  const std::vector<CellBounds> rects = UpdateRects(*plan, {CellBounds{0, 0, 1, 1}}, 8);
  ASSERT_EQ(rects.size(), 1u);
  auto cdr = OccupancyGridUpdateCdr(src, *plan, rects[0], Ros2Time{1, 2}, "map");
  ASSERT_TRUE(cdr.ok());
  const std::string want = Bytes({0x00, 0x01, 0x00, 0x00}) + Bytes({1, 0, 0, 0, 2, 0, 0, 0}) +
                           Bytes({4, 0, 0, 0, 'm', 'a', 'p', 0}) +
                           Bytes({1, 0, 0, 0, 0, 0, 0, 0}) +  // x 1 (from the west edge), y 0
                           Bytes({1, 0, 0, 0, 1, 0, 0, 0}) +  // width 1, height 1
                           Bytes({1, 0, 0, 0, 100});          // data
  EXPECT_EQ(Hex(*cdr), Hex(want));
}

TEST(OccupancyGridMessages, UpdateRectsAreClippedRoundedAndBounded) {
  WorldGridMapSource src(0.05);
  src.add(0, 0, 1.0f, kClamp);
  src.add(7, 5, 1.0f, kClamp);  // bounds [0, 8) x [0, 6)
  MapExportOptions o;
  o.level = 1;
  auto plan = PlanMapExport(src, o);  // blocks [0, 4) x [0, 3)
  ASSERT_TRUE(plan.ok());
  std::vector<CellBounds> r = UpdateRects(*plan, {CellBounds{3, 1, 4, 2}, CellBounds{-10, -10, -5, -5},
                                                  CellBounds{6, 4, 20, 20}}, 8);
  ASSERT_EQ(r.size(), 2u);  // the one outside the map is dropped
  EXPECT_EQ(r[0].min_x, 1);
  EXPECT_EQ(r[0].min_y, 0);
  EXPECT_EQ(r[0].max_x, 2);
  EXPECT_EQ(r[0].max_y, 1);
  EXPECT_EQ(r[1].min_x, 3);
  EXPECT_EQ(r[1].min_y, 2);
  EXPECT_EQ(r[1].max_x, 4);  // clipped to the map
  EXPECT_EQ(r[1].max_y, 3);
  r = UpdateRects(*plan, {CellBounds{0, 0, 1, 1}, CellBounds{6, 4, 7, 5}}, 1);
  ASSERT_EQ(r.size(), 1u);  // more than max_rects: one bounding box
  EXPECT_EQ(r[0].min_x, 0);
  EXPECT_EQ(r[0].max_x, 4);
  EXPECT_EQ(r[0].max_y, 3);
}

TEST(OccupancyGridMessages, ACapAboveTheMapPicksACoarserLevel) {
  WorldGridMapSource src(0.05);
  src.add(0, 0, 1.0f, kClamp);
  src.add(99, 99, 1.0f, kClamp);  // 100 x 100 cells
  auto fine = PlanOccupancyGrid(src, 10000);
  ASSERT_TRUE(fine.ok());
  EXPECT_EQ(fine->level, 0);
  auto coarse = PlanOccupancyGrid(src, 9999);
  ASSERT_TRUE(coarse.ok());
  EXPECT_EQ(coarse->level, 1);  // 50 x 50
  EXPECT_EQ(coarse->width, 50);
  EXPECT_FALSE(SameGrid(*fine, *coarse));
}

TEST(OccupancyGridMessages, TheEmptyMapIsOneUnknownCell) {
  WorldGridMapSource src(0.05);
  auto plan = PlanOccupancyGrid(src, 10);
  ASSERT_TRUE(plan.ok());
  auto cells = ReadOccupancy(src, *plan, plan->blocks);
  ASSERT_TRUE(cells.ok());
  EXPECT_EQ(*cells, std::vector<int8_t>{-1});
  EXPECT_TRUE(UpdateRects(*plan, {CellBounds{0, 0, 5, 5}}, 8).empty());
  EXPECT_TRUE(OccupancyGridCdr(src, *plan, {}, "map").ok());
}

}  // namespace
}  // namespace tessera::foxglove
