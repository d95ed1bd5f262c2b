// `bench wavelet --method live` (bench/WaveletLiveReplay.h): the replay's world map is
// the one the gateway path builds, here put together by hand from the same pieces
// (the laser model, its wire codec, fusion's GridFuser and MapDeltaTracker, the
// gateway's WorldMap), within the tolerance the gateway's map keeps against fusion's
// grid (2e-4 log-odds, tests/gateway/WorldMapTest.cc).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "bench/WaveletBenchmark.h"
#include "bench/WaveletLiveReplay.h"
#include "components/LaserModelBuilder.h"
#include "core/MapUpdate.h"
#include "dds/SensorModelCodec.h"
#include "fusion/FusionLanes.h"
#include "fusion/GridFuser.h"
#include "gateway/WorldMap.h"

#include "support/RoomRange.h"

namespace tessera {
namespace {

constexpr double kCell = 0.05;
constexpr float kTolerance = 2e-4f;
constexpr int kBeams = 181;
constexpr double kMaxRangeM = 8.0;

// A robot driving along the room's x axis, turning a little; scans `period_s` apart.
std::vector<LaserScan> RoomScans(int count, double period_s) {
  std::vector<LaserScan> scans;
  for (int k = 0; k < count; ++k) {
    LaserScan s;
    s.stamp_s = 1000.0 + k * period_s;
    s.geometry = BeamGeometry{-M_PI / 2, M_PI / (kBeams - 1), kBeams, M_PI / (kBeams - 1)};
    s.max_range_m = kMaxRangeM;
    s.T_world_vehicle = Pose2{-1.5 + 0.3 * k, 0.1 * std::sin(k), 0.2 * k};
    for (int b = 0; b < kBeams; ++b)
      s.ranges_m.push_back(static_cast<float>(RoomRange(
          s.T_world_vehicle.x_m, s.T_world_vehicle.y_m, s.T_world_vehicle.yaw_rad + s.geometry.angleOf(b), kMaxRangeM)));
    scans.push_back(s);
  }
  return scans;
}

// The gateway path by hand: every scan modelled, sent through the wire codec, fused,
// and all it changed applied to a WorldMap as one tessera/map_update.
struct ByHand {
  ByHand() : map(WorldMapOptions{kCell}) {
    GridFuserOptions o;
    o.cell_m = kCell;
    auto lanes = MakeFusionLanes(WarpBackendKind::kCpu, 1);
    EXPECT_TRUE(lanes.ok());
    fuser.emplace(o, std::move(*lanes));
  }
  void add(const LaserScan& scan) {
    auto builder = LaserModelBuilder::Create(LaserModelOptions{});
    ASSERT_TRUE(builder.ok());
    auto model = builder->build(scan, nullptr);
    ASSERT_TRUE(model.ok()) << model.error().ToString();
    SensorModelSample s;
    s.sensor_id = "laser";
    s.sequence = ++sequence;
    s.stamp_ns = static_cast<int64_t>(std::llround(scan.stamp_s * 1e9));
    s.T_vehicle_sensor = scan.T_vehicle_sensor;
    s.T_world_vehicle = scan.T_world_vehicle;
    s.model = std::move(*model);
    msg::SensorModel wire;
    ASSERT_TRUE(EncodeSensorModel(s, SensorModelCodecOptions{}, wire).ok());
    auto decoded = DecodeSensorModel(wire);
    ASSERT_TRUE(decoded.ok());
    ASSERT_TRUE(fuser->fuse(*decoded).ok());
    MapUpdate u;
    u.session_id = 99;
    u.sequence = sequence;
    u.cell_m = kCell;
    for (const ChunkKey& k : fuser->grid().takeDirty()) {
      ChunkDelta d;
      if (tracker.diff(k, fuser->grid().findChunk(k)->data(), ++revision, d)) u.chunks.push_back(std::move(d));
    }
    ASSERT_TRUE(map.apply(u).ok());
  }
  std::optional<GridFuser> fuser;
  MapDeltaTracker tracker;
  WorldMap map;
  uint64_t sequence = 0, revision = 0;
};

// Every cell of `grid` (fusion's) in both maps: the same observed state, values
// within the tolerance. Returns the observed cells.
int64_t ExpectSameMap(const WorldMap& live, const WorldMap& by_hand, const WorldGrid& grid) {
  int64_t known = 0;
  const int n = WorldGrid::kChunkCells;
  grid.forEachChunk([&](ChunkKey k, const WorldGrid::Chunk& c) {
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const int64_t ix = int64_t{k.cx} * n + x, iy = int64_t{k.cy} * n + y;
        const float v = c[static_cast<size_t>(y * n + x)];
        ASSERT_EQ(live.observed(ix, iy), !std::isnan(v)) << ix << "," << iy;
        ASSERT_EQ(by_hand.observed(ix, iy), !std::isnan(v)) << ix << "," << iy;
        if (std::isnan(v)) continue;
        ++known;
        ASSERT_NEAR(live.cell(ix, iy), by_hand.cell(ix, iy), kTolerance) << ix << "," << iy;
        ASSERT_NEAR(live.cell(ix, iy), v, kTolerance) << ix << "," << iy;
      }
  });
  return known;
}

TEST(WaveletLiveReplay, HoldsTheMapTheGatewayPathBuildsByHand) {
  // 0.1 s apart: fusion publishes every 0.25 s of the scans' clock, so a publication
  // holds two or three scans and the last ones go out only with finish().
  const std::vector<LaserScan> scans = RoomScans(12, 0.1);
  WaveletLiveOptions o;
  o.cell_m = kCell;
  auto live = WaveletLiveReplay::Create(o);
  ASSERT_TRUE(live.ok()) << live.error().ToString();
  ByHand by_hand;
  for (const LaserScan& s : scans) {
    ASSERT_TRUE((*live)->addScan(s).ok());
    by_hand.add(s);
  }
  ASSERT_TRUE((*live)->finish().ok());
  EXPECT_EQ((*live)->scansFused(), scans.size());
  EXPECT_EQ((*live)->scansRejected(), 0u);
  EXPECT_GE((*live)->publications().size(), 4u);
  EXPECT_LT((*live)->publications().size(), scans.size());
  const int64_t known = ExpectSameMap((*live)->worldMap(), by_hand.map, by_hand.fuser->grid());
  EXPECT_GT(known, 2000);
  EXPECT_EQ((*live)->worldMap().status()["map"]["known_cells"], by_hand.map.status()["map"]["known_cells"]);
  // The gateway's own accounting of what went in.
  const nlohmann::json st = (*live)->worldMap().status()["map"];
  EXPECT_GT(st["updates_applied"].get<uint64_t>(), 0u);
  EXPECT_EQ(st["updates_rejected"].get<uint64_t>(), 0u);
  EXPECT_EQ(st["nodes"].get<size_t>(), (*live)->worldMap().nodeCount());
  EXPECT_GT((*live)->worldMap().nodeCount(), 1u);
}

// The command's path: a CARMEN log of the same scans through RunWaveletBenchmark.
TEST(WaveletLiveReplay, TheBenchmarkReportsTheGatewaysTreeAsHeld) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("wavelet_live_" + std::to_string(getpid()) + ".log");
  {
    std::ofstream f(path);
    for (const LaserScan& s : RoomScans(12, 0.1)) {
      f << "FLASER " << kBeams;
      for (float r : s.ranges_m) f << ' ' << r;
      char pose[128];
      std::snprintf(pose, sizeof pose, " %.6f %.6f %.6f", s.T_world_vehicle.x_m, s.T_world_vehicle.y_m,
                    s.T_world_vehicle.yaw_rad);
      f << pose << pose << ' ' << s.stamp_s << " host " << s.stamp_s << '\n';
    }
  }
  WaveletBenchmarkOptions o;
  o.log_path = path.string();
  o.cell_m = kCell;
  o.method = WaveletInsertMethod::kLive;
  auto r = RunWaveletBenchmark(o);
  std::filesystem::remove(path);
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  EXPECT_EQ(r->scans, 12);
  EXPECT_EQ(r->live_scans_fused, 12);
  EXPECT_EQ(r->bytes_wavelet, r->bytes_wavelet_before_compact);  // the gateway's tree as it holds it
  EXPECT_GE(r->bytes_wavelet, r->live_bytes_wavelet_compacted);
  EXPECT_GT(r->live_bytes_wavelet_compacted, 0);
  EXPECT_GT(r->nodes, 1u);
  EXPECT_LE(r->live_max_abs_diff_vs_published, kTolerance);
  EXPECT_EQ(r->live_observed_mismatch_vs_published, 0);
  EXPECT_EQ(r->live_cells_off_published, 0);
  EXPECT_EQ(r->live_cells_off_published_never_evicted, 0);
  EXPECT_GT(r->live_publications, 1);
  EXPECT_GT(r->bytes_dense, 0);
}

}  // namespace
}  // namespace tessera
