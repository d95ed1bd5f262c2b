// The OctoMap comparator of `bench octree` (bench/OctomapOctreeComparator.h): its points
// are the inserter's rays (same pixels, same rules, the hit in the same voxel), and on a
// wall seen from two poses OctoMap and the wavelet octree agree voxel by voxel.
#include "bench/OctomapOctreeComparator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <tuple>
#include <vector>

namespace tessera {
namespace {

constexpr double kVoxelM = 0.05;

using Key = std::tuple<int64_t, int64_t, int64_t>;

// A 6x4 camera, every pixel's depth of its own: no data (NaN, 0, negative, infinite),
// below min_range_m, at or beyond max_range_m, and hits between.
DepthCamera SmallCamera() { return {{4.0, 4.0, 2.5, 1.5}, 6, 4}; }

DepthImage SmallImage() {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  return {6, 4, {1.013f, nan,   0.0f,  2.217f, 0.3f,  1.571f,  //
                 7.5f,   1.9f,  -1.0f, 0.77f,  2.61f, 5.95f,   //
                 3.33f,  inf,   1.24f, 6.0f,   0.49f, 2.02f,   //
                 1.45f,  2.88f, 0.93f, 4.41f,  1.17f, 3.71f}};
}

// Rotated and off every voxel face, so that no hit lies on a face.
Transform3 Pose() {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, 0.4).normalized())),
          Eigen::Vector3d(0.013, -0.021, 0.007)};
}

Key VoxelOf(const Eigen::Vector3d& p) {
  return {static_cast<int64_t>(std::floor(p.x() / kVoxelM)), static_cast<int64_t>(std::floor(p.y() / kVoxelM)),
          static_cast<int64_t>(std::floor(p.z() / kVoxelM))};
}

void ExpectSameRays(const DepthFrameInsertOptions& o) {
  auto in = DepthFrameOctreeInserter::Create(SmallCamera(), o);
  ASSERT_TRUE(in.ok()) << in.error().ToString();
  DepthFrameInsertStats st;
  auto up = in->computeUpdate(SmallImage(), Pose(), kVoxelM, int64_t{1} << 20, &st);
  ASSERT_TRUE(up.ok()) << up.error().ToString();
  const std::vector<Eigen::Vector3d> points = DepthFrameWorldPoints(SmallCamera(), o, SmallImage(), Pose());
  const bool no_impact = o.no_return == NoReturnPolicy::kNoImpact;
  ASSERT_EQ(static_cast<int64_t>(points.size()), st.rays_hit + (no_impact ? st.pixels_no_return : 0));
  // The ideal model: the inserter's positive voxels are its hit voxels; the points that
  // are hits (range below max_range_m) fall in exactly those.
  std::set<Key> hit_voxels, point_voxels;
  for (const VoxelDelta& d : up->voxels)
    if (d.delta > 0.0f) hit_voxels.insert({d.voxel.x, d.voxel.y, d.voxel.z});
  for (const Eigen::Vector3d& p : points) {
    const double range_m = (p - Pose().translation_m).norm();
    EXPECT_GE(range_m, o.min_range_m);
    if (range_m < o.max_range_m) point_voxels.insert(VoxelOf(p));
  }
  EXPECT_EQ(point_voxels, hit_voxels);
  EXPECT_FALSE(hit_voxels.empty());
}

TEST(OctomapOctreeComparatorTest, PointsAreTheInsertersRays) {
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kIdeal;
  ExpectSameRays(o);
  o.pixel_stride = 2;
  ExpectSameRays(o);
  o.pixel_stride = 1;
  o.min_range_m = 1.2;
  o.max_range_m = 4.0;
  ExpectSameRays(o);
  o.no_return = NoReturnPolicy::kNoImpact;
  ExpectSameRays(o);
}

// A wall 2 m ahead, seen from two camera positions: both maps free before it and occupied
// on it, voxel by voxel, with few voxels that only one of them observed (rays that graze
// a voxel's corner are traced by each its own way).
TEST(OctomapOctreeComparatorTest, AgreesOnAWall) {
  const DepthCamera camera{{20.0, 20.0, 15.5, 11.5}, 32, 24};
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kIdeal;
  WaveletOctreeOptions tree_options;
  tree_options.voxel_m = kVoxelM;
  WaveletOctree octree(tree_options);
  auto in = DepthFrameOctreeInserter::Create(camera, o);
  ASSERT_TRUE(in.ok()) << in.error().ToString();
  auto octomap = MakeOctomapOctreeComparator();
  ASSERT_TRUE(octomap->begin(camera, o, tree_options).ok());
  for (const double x_m : {0.011, 0.137}) {
    const Transform3 T{Eigen::Quaterniond::Identity(), Eigen::Vector3d(x_m, 0.023, 0.009)};
    // The wall at z = 2.012 m, off the voxel faces.
    const DepthImage wall{32, 24, std::vector<float>(32 * 24, static_cast<float>(2.012 - T.translation_m.z()))};
    ASSERT_TRUE(in->insert(wall, T, octree).ok());
    ASSERT_TRUE(octomap->insert(wall, T).ok());
  }
  auto figures = octomap->compare(octree);
  ASSERT_TRUE(figures.ok()) << figures.error().ToString();
  const nlohmann::ordered_json& j = *figures;
  const int64_t both = j["both_observed"];
  EXPECT_GT(both, 1000);
  EXPECT_GT(j["class_agreement"].get<double>(), 0.97);
  EXPECT_LT(j["observed_only_tessera"].get<int64_t>(), both / 20);
  EXPECT_LT(j["observed_only_octomap"].get<int64_t>(), both / 20);
  EXPECT_GT(j["bytes"].get<double>(), 0.0);
  EXPECT_GT(j["nodes"].get<int64_t>(), 0);
}

}  // namespace
}  // namespace tessera
