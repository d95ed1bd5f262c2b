#include "wavelet/OctreePly.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "wavelet/FusedRoom.h"

namespace tessera {
namespace {

using namespace tessera::testing;

constexpr double kVoxelM = 0.1;

WaveletOctree MakePlyOctree() {
  WaveletOctreeOptions o;
  o.voxel_m = kVoxelM;
  return WaveletOctree(o);
}

// --- A tiny PLY reader: exactly the header WriteOctreePly promises, then the body ------

struct Vertex {
  float x, y, z, log_odds;
};

struct ParsedPly {
  bool ok = false;
  std::string why;
  bool binary = false;
  int64_t declared = -1;
  std::vector<Vertex> vertices;
};

ParsedPly ReadPly(const std::string& bytes) {
  ParsedPly p;
  size_t pos = 0;
  auto line = [&](std::string& out) {
    const size_t nl = bytes.find('\n', pos);
    if (nl == std::string::npos) return false;
    out = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    return true;
  };
  std::string l;
  if (!line(l) || l != "ply") return p.why = "no magic", p;
  if (!line(l)) return p.why = "no format", p;
  if (l == "format binary_little_endian 1.0")
    p.binary = true;
  else if (l != "format ascii 1.0")
    return p.why = "format: " + l, p;
  std::vector<std::string> props;
  while (line(l) && l != "end_header") {
    if (l.rfind("comment ", 0) == 0) continue;
    if (l.rfind("element vertex ", 0) == 0) {
      p.declared = std::stoll(l.substr(15));
    } else if (l.rfind("property float ", 0) == 0) {
      props.push_back(l.substr(15));
    } else {
      return p.why = "header line: " + l, p;
    }
  }
  if (l != "end_header") return p.why = "no end_header", p;
  if (props != std::vector<std::string>{"x", "y", "z", "log_odds"}) return p.why = "properties", p;
  if (p.declared < 0) return p.why = "no vertex count", p;
  const std::string body = bytes.substr(pos);
  if (p.binary) {
    if (body.size() != static_cast<size_t>(p.declared) * 16) return p.why = "binary body size", p;
    for (int64_t i = 0; i < p.declared; ++i) {
      float f[4];
      for (int k = 0; k < 4; ++k) {
        uint32_t u = 0;
        for (int b = 0; b < 4; ++b) {
          const auto byte = static_cast<unsigned char>(body[static_cast<size_t>(i * 16 + k * 4 + b)]);
          u |= static_cast<uint32_t>(byte) << (8 * b);
        }
        std::memcpy(&f[k], &u, 4);
      }
      p.vertices.push_back({f[0], f[1], f[2], f[3]});
    }
  } else {
    std::istringstream in(body);
    Vertex v;
    while (in >> v.x >> v.y >> v.z >> v.log_odds) p.vertices.push_back(v);
    if (!in.eof()) return p.why = "ascii body", p;
    if (static_cast<int64_t>(p.vertices.size()) != p.declared) return p.why = "ascii vertex count", p;
  }
  p.ok = true;
  return p;
}

ParsedPly Export(const WaveletOctree& t, OctreePlyOptions o, PlyFormat format = PlyFormat::kBinaryLittleEndian) {
  o.format = format;
  auto s = OctreePlyString(t, o);
  if (!s.ok()) {
    ParsedPly p;
    p.why = s.error().ToString();
    return p;
  }
  return ReadPly(*s);
}

// Block key of level `level` recovered from a vertex (centres lie mid-block).
std::tuple<int64_t, int64_t, int64_t> KeyOf(const Vertex& v, int level) {
  const double side = kVoxelM * static_cast<double>(int64_t{1} << level);
  return {static_cast<int64_t>(std::floor(v.x / side)), static_cast<int64_t>(std::floor(v.y / side)),
          static_cast<int64_t>(std::floor(v.z / side))};
}

float Centre(int64_t i, int level = 0) {
  return static_cast<float>((static_cast<double>(i) + 0.5) * kVoxelM * static_cast<double>(int64_t{1} << level));
}

void ExpectVertex(const Vertex& v, int64_t x, int64_t y, int64_t z, float value, int level = 0) {
  EXPECT_EQ(v.x, Centre(x, level));
  EXPECT_EQ(v.y, Centre(y, level));
  EXPECT_EQ(v.z, Centre(z, level));
  EXPECT_NEAR(v.log_odds, value, 1e-5);
}

// --- Hand-built octrees ---------------------------------------------------------------

TEST(OctreePlyTest, EmptyOctreeGivesZeroVertices) {
  const WaveletOctree t = MakePlyOctree();
  for (PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    const ParsedPly p = Export(t, {}, f);
    ASSERT_TRUE(p.ok) << p.why;
    EXPECT_EQ(p.declared, 0);
    EXPECT_TRUE(p.vertices.empty());
  }
  auto s = OctreePlyString(t, {});
  ASSERT_TRUE(s.ok());
  EXPECT_NE(s->find("element vertex 0\n"), std::string::npos);
  EXPECT_EQ(s->substr(s->size() - 11), "end_header\n");
}

void AddHandBuilt(WaveletOctree& t) {
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 2.0f).ok());
  ASSERT_TRUE(t.addDelta({-3, 2, 5}, 1.0f).ok());
  ASSERT_TRUE(t.addDelta({1, 1, 1}, -1.0f).ok());  // free
  ASSERT_TRUE(t.addDelta({4, 0, 0}, 1.0f).ok());   // observed 0: not above the threshold
  ASSERT_TRUE(t.addDelta({4, 0, 0}, -1.0f).ok());
}

TEST(OctreePlyTest, OccupiedVoxelsAtTheirCentresInBothFormats) {
  WaveletOctree t = MakePlyOctree();
  AddHandBuilt(t);
  const ParsedPly a = Export(t, {}, PlyFormat::kAscii);
  const ParsedPly b = Export(t, {}, PlyFormat::kBinaryLittleEndian);
  ASSERT_TRUE(a.ok) << a.why;
  ASSERT_TRUE(b.ok) << b.why;
  ASSERT_EQ(b.declared, 2);
  ASSERT_EQ(b.vertices.size(), 2u);
  ExpectVertex(b.vertices[0], 0, 0, 0, 2.0f);  // z first: z = 0 before z = 5
  ExpectVertex(b.vertices[1], -3, 2, 5, 1.0f);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i)  // 9 digits read back bit for bit
    EXPECT_EQ(std::memcmp(&a.vertices[i], &b.vertices[i], sizeof(Vertex)), 0) << i;

  // The stream and the string give the same bytes, and the stats the count.
  std::ostringstream out;
  auto st = WriteOctreePly(t, {}, out);
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->vertices, 2);
  EXPECT_EQ(out.str(), *OctreePlyString(t, {}));

  OctreePlyOptions high;
  high.occupied_threshold_log_odds = 1.5f;
  const ParsedPly h = Export(t, high);
  ASSERT_TRUE(h.ok);
  ASSERT_EQ(h.vertices.size(), 1u);
  ExpectVertex(h.vertices[0], 0, 0, 0, 2.0f);
}

TEST(OctreePlyTest, BoxKeepsVoxelsWhoseCentreLiesInIt) {
  WaveletOctree t = MakePlyOctree();
  AddHandBuilt(t);
  OctreePlyOptions o;
  o.box_m = OctreeExportBox{-1.0, -1.0, -1.0, 0.1, 0.1, 0.1};
  ParsedPly p = Export(t, o);
  ASSERT_TRUE(p.ok) << p.why;
  ASSERT_EQ(p.vertices.size(), 1u);
  ExpectVertex(p.vertices[0], 0, 0, 0, 2.0f);
  // A bound on voxel (0, 0, 0)'s centre: in at min, out at max.
  o.box_m = OctreeExportBox{0.05, -1.0, -1.0, 1.0, 1.0, 1.0};
  p = Export(t, o);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.vertices.size(), 1u);
  o.box_m = OctreeExportBox{-1.0, -1.0, -1.0, 0.05, 1.0, 1.0};
  p = Export(t, o);
  ASSERT_TRUE(p.ok);
  ASSERT_EQ(p.vertices.size(), 1u);
  ExpectVertex(p.vertices[0], -3, 2, 5, 1.0f);
  // A box that holds no occupied voxel.
  o.box_m = OctreeExportBox{5.0, 5.0, 5.0, 6.0, 6.0, 6.0};
  p = Export(t, o);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.declared, 0);
}

TEST(OctreePlyTest, LevelExportsBlockMaxima) {
  WaveletOctree t = MakePlyOctree();
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 2.0f).ok());
  ASSERT_TRUE(t.addDelta({1, 1, 1}, 3.0f).ok());
  ASSERT_TRUE(t.addDelta({1, 0, 0}, -6.0f).ok());  // the block's mean over observed voxels is below 0
  ASSERT_TRUE(t.addDelta({-3, 2, 5}, 1.0f).ok());
  OctreePlyOptions o;
  o.level = 1;
  ParsedPly p = Export(t, o);
  ASSERT_TRUE(p.ok) << p.why;
  ASSERT_EQ(p.vertices.size(), 2u);
  ExpectVertex(p.vertices[0], 0, 0, 0, 3.0f, 1);  // the maximum, not the mean
  ExpectVertex(p.vertices[1], -2, 1, 2, 1.0f, 1);

  // A uniform occupied block of 8^3 voxels: 512 voxels, 64 level-1 blocks, one of level 3.
  ASSERT_TRUE(t.addBlock({3, 1, 0, 0}, 1.0f).ok());
  const std::array<size_t, 4> expected{{512 + 3, 64 + 2, 8 + 2, 1 + 2}};
  for (int level = 0; level <= 3; ++level) {
    o.level = level;
    p = Export(t, o);
    ASSERT_TRUE(p.ok) << p.why;
    EXPECT_EQ(p.vertices.size(), expected[static_cast<size_t>(level)]) << level;
  }
  // Level 5: everything in x, y, z >= 0 is one block; (-3, 2, 5) is in block (-1, 0, 0).
  o.level = 5;
  p = Export(t, o);
  ASSERT_TRUE(p.ok);
  ASSERT_EQ(p.vertices.size(), 2u);
  ExpectVertex(p.vertices[0], -1, 0, 0, 1.0f, 5);
  ExpectVertex(p.vertices[1], 0, 0, 0, 3.0f, 5);
  // Above the root's level: still the two blocks about the origin.
  o.level = WaveletOctree::kMaxRootLevel;
  p = Export(t, o);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.vertices.size(), 2u);
}

TEST(OctreePlyTest, MoreThanMaxVerticesIsRefusedAndWritesNothing) {
  WaveletOctree t = MakePlyOctree();
  ASSERT_TRUE(t.addBlock({3, 0, 0, 0}, 1.0f).ok());  // 512 voxels
  OctreePlyOptions o;
  o.max_vertices = 511;
  std::ostringstream out;
  auto st = WriteOctreePly(t, o, out);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().kind, ErrorKind::kOutOfRange);
  EXPECT_TRUE(out.str().empty());
  o.max_vertices = 512;
  EXPECT_TRUE(WriteOctreePly(t, o, out).ok());
  // Voxels one by one (not a whole block) are counted as well.
  WaveletOctree u = MakePlyOctree();
  for (int x = 0; x < 10; ++x) ASSERT_TRUE(u.addDelta({x * 3, 0, 0}, 1.0f).ok());
  o.max_vertices = 9;
  EXPECT_FALSE(OctreePlyString(u, o).ok());
}

TEST(OctreePlyTest, FailingStreamIsAnIoError) {
  WaveletOctree t = MakePlyOctree();
  ASSERT_TRUE(t.addDelta({0, 0, 0}, 1.0f).ok());
  std::ostringstream out;
  out.setstate(std::ios::badbit);
  auto st = WriteOctreePly(t, {}, out);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().kind, ErrorKind::kIo);
}

TEST(OctreePlyTest, BadOptionsAreRefused) {
  const WaveletOctree t = MakePlyOctree();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    OctreePlyOptions o;
    const char* word;
  };
  std::vector<Case> cases(6);
  cases[0].o.occupied_threshold_log_odds = std::numeric_limits<float>::infinity();
  cases[0].word = "occupied_threshold_log_odds";
  cases[1].o.level = -1;
  cases[1].word = "level";
  cases[2].o.level = WaveletOctree::kMaxRootLevel + 1;
  cases[2].word = "level";
  cases[3].o.box_m = OctreeExportBox{0, 0, 0, 1, 0, 1};  // empty in y
  cases[3].word = "min_y_m";
  cases[4].o.box_m = OctreeExportBox{nan, 0, 0, 1, 1, 1};
  cases[4].word = "finite";
  cases[5].o.max_vertices = -1;
  cases[5].word = "max_vertices";
  for (const Case& c : cases) {
    EXPECT_FALSE(c.o.validate().ok());
    std::ostringstream out;
    auto st = WriteOctreePly(t, c.o, out);
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error().kind, ErrorKind::kInvalidArgument);
    EXPECT_NE(st.error().message.find(c.word), std::string::npos) << st.error().message;
    EXPECT_TRUE(out.str().empty());
  }
  EXPECT_TRUE(OctreePlyOptions{}.validate().ok());
}

// --- The room -------------------------------------------------------------------------

using Key = std::tuple<int64_t, int64_t, int64_t>;

// The rule applied voxel by voxel (voxel()): the largest observed value of each level-L
// block of [-32, 32)^3 above 0, whose centre is in `box` when given.
std::map<Key, float> Reference(const WaveletOctree& t, int level, const std::optional<OctreeExportBox>& box) {
  std::map<Key, float> ref;
  for (int64_t z = -32; z < 32; ++z)
    for (int64_t y = -32; y < 32; ++y)
      for (int64_t x = -32; x < 32; ++x) {
        const VoxelRead r = t.voxel({x, y, z});
        if (r.state != VoxelState::kObserved || !(r.log_odds > 0.0f)) continue;
        const Key k{x >> level, y >> level, z >> level};
        if (box) {
          const double cx = Centre(std::get<0>(k), level), cy = Centre(std::get<1>(k), level),
                       cz = Centre(std::get<2>(k), level);
          if (!(cx >= box->min_x_m && cx < box->max_x_m && cy >= box->min_y_m && cy < box->max_y_m &&
                cz >= box->min_z_m && cz < box->max_z_m))
            continue;
        }
        auto [it, inserted] = ref.try_emplace(k, r.log_odds);
        if (!inserted) it->second = std::max(it->second, r.log_odds);
      }
  return ref;
}

int64_t CompareWithReference(const ParsedPly& p, const std::map<Key, float>& ref, int level) {
  EXPECT_TRUE(p.ok) << p.why;
  EXPECT_EQ(p.vertices.size(), ref.size());
  int64_t matched = 0;
  for (const Vertex& v : p.vertices) {
    auto it = ref.find(KeyOf(v, level));
    if (it == ref.end()) {
      ADD_FAILURE() << "unexpected vertex " << v.x << " " << v.y << " " << v.z;
      continue;
    }
    EXPECT_NEAR(v.log_odds, it->second, 1e-5);
    ++matched;
  }
  return matched;
}

TEST(OctreePlyTest, RoomExportEqualsTheVoxelByVoxelRuleAndLiesOnTheWalls) {
  const WaveletOctree t = FuseRoom();
  ASSERT_GT(t.observedCount(), 0);
  OctreePlyStats stats;
  auto bytes = OctreePlyString(t, {}, &stats);
  ASSERT_TRUE(bytes.ok());
  const ParsedPly p = ReadPly(*bytes);
  const std::map<Key, float> ref = Reference(t, 0, std::nullopt);
  const int64_t matched = CompareWithReference(p, ref, 0);
  // Every vertex on the room's shell (RoomBox's surfaces lie mid-voxel): walls x = -20, 19,
  // y = -15, 14, floor z = 0, ceiling z = 23.
  int64_t off_shell = 0;
  for (const Vertex& v : p.vertices) {
    const auto [x, y, z] = KeyOf(v, 0);
    off_shell += (x == -20 || x == 19 || y == -15 || y == 14 || z == 0 || z == 23) ? 0 : 1;
  }
  EXPECT_EQ(off_shell, 0);
  EXPECT_GT(matched, 500);
  EXPECT_EQ(Export(t, {}, PlyFormat::kAscii).vertices.size(), p.vertices.size());

  // Level 2 in a box through the -x wall and the floor.
  OctreePlyOptions o;
  o.level = 2;
  o.box_m = OctreeExportBox{-3.0, -1.0, -0.5, 0.0, 1.0, 1.0};
  const ParsedPly coarse = Export(t, o);
  const int64_t coarse_matched = CompareWithReference(coarse, Reference(t, 2, o.box_m), 2);
  EXPECT_GT(coarse_matched, 0);
  std::printf("room PLY: %lld vertices at level 0 (= the voxel-by-voxel rule over [-32, 32)^3, all on the walls, "
              "floor and ceiling), %lld blocks walked of %lld observed voxels; level 2 in a box: %lld vertices\n",
              static_cast<long long>(matched), static_cast<long long>(stats.blocks_visited),
              static_cast<long long>(t.observedCount()), static_cast<long long>(coarse_matched));
}

}  // namespace
}  // namespace tessera
