#include "wavelet/DepthFrameOctreeInserter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <tuple>
#include <vector>

#include "wavelet/DepthRoomRenderer.h"

namespace tessera {
namespace {

using namespace tessera::testing;

constexpr double kVoxelM = 0.1;

float Logit(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

WaveletOctree MakeOctree(double voxel_m = kVoxelM) {
  WaveletOctreeOptions o;
  o.voxel_m = voxel_m;
  return WaveletOctree(o);
}

// A 1xN camera whose pixels look along +z (fx large: pixel u's ray is (u / fx, 0, 1)).
DepthCamera NarrowCamera(int width, double fx) {
  DepthCamera c;
  c.intrinsics = {fx, fx, 0.0, 0.0};
  c.width_px = width;
  c.height_px = 1;
  return c;
}

DepthImage Image(int width, int height, std::vector<float> depth) {
  return DepthImage{width, height, std::move(depth)};
}

// The camera at the centre of voxel (0, 0, 0), looking along world +z.
Transform3 AtVoxelZero() { return {Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.05, 0.05, 0.05)}; }

// --- One ray, by hand -----------------------------------------------------------------

TEST(DepthFrameOctreeInserterTest, OneRayIdealModelByHand) {
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kIdeal;
  auto in = DepthFrameOctreeInserter::Create(NarrowCamera(1, 500.0), o);
  ASSERT_TRUE(in.ok()) << in.error().ToString();
  WaveletOctree t = MakeOctree();
  // Depth 1.03 m from z = 0.05: the hit at z = 1.08, in voxel 10 ([1.0, 1.1)).
  ASSERT_TRUE(in->insert(Image(1, 1, {1.03f}), AtVoxelZero(), t).ok());
  const float l_free = Logit(0.4), l_occ = Logit(0.7);  // prior 0.5: log-odds 0
  EXPECT_FLOAT_EQ(in->freeLogOdds(), l_free);
  EXPECT_FLOAT_EQ(in->occupiedLogOdds(), l_occ);
  for (int z = 0; z < 10; ++z) {
    const VoxelRead r = t.voxel({0, 0, z});
    EXPECT_EQ(r.state, VoxelState::kObserved) << z;
    EXPECT_NEAR(r.log_odds, l_free, 1e-6) << z;
  }
  EXPECT_NEAR(t.voxel({0, 0, 10}).log_odds, l_occ, 1e-6);
  EXPECT_EQ(t.voxel({0, 0, 11}).state, VoxelState::kUnknown);  // behind the hit
  EXPECT_EQ(t.voxel({1, 0, 5}).state, VoxelState::kUnknown);   // beside the ray
  EXPECT_EQ(t.observedCount(), 11);
  EXPECT_EQ(in->framesInserted(), 1);
}

TEST(DepthFrameOctreeInserterTest, OneRayHalfGaussianRisesBeforeTheHitOnly) {
  DepthFrameInsertOptions o;  // kHalfGaussian
  auto in = DepthFrameOctreeInserter::Create(NarrowCamera(1, 500.0), o);
  ASSERT_TRUE(in.ok());
  WaveletOctree t = MakeOctree();
  // Depth 0.955 m: the hit at z = 1.005 (voxel 10), 5 mm past voxel 9's far face
  // (ray range 0.95 m there). σ(0.955) = 0.0022 (Table 5.1, clamped below 1 m), so
  // voxel 9 is within 4σ of the hit: p = 0.4 + 0.3 exp(-0.005² / (2σ²)).
  DepthFrameInsertStats st;
  ASSERT_TRUE(in->insert(Image(1, 1, {0.955f}), AtVoxelZero(), t, &st).ok());
  const double sigma = 0.0022, d = 0.005;
  const double w = std::exp(-d * d / (2.0 * sigma * sigma));
  EXPECT_NEAR(t.voxel({0, 0, 9}).log_odds, Logit(0.4 + 0.3 * w), 1e-5);
  EXPECT_NEAR(t.voxel({0, 0, 8}).log_odds, Logit(0.4), 1e-6);
  EXPECT_NEAR(t.voxel({0, 0, 10}).log_odds, Logit(0.7), 1e-6);
  EXPECT_EQ(t.voxel({0, 0, 11}).state, VoxelState::kUnknown);
  EXPECT_EQ(st.rays_hit, 1);
  EXPECT_EQ(st.voxels_updated, 11);
  EXPECT_EQ(st.voxels_occupied, 1);
}

TEST(DepthFrameOctreeInserterTest, OneRayGaussianDecaysBehindTheHit) {
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kGaussian;
  auto in = DepthFrameOctreeInserter::Create(NarrowCamera(1, 500.0), o);
  ASSERT_TRUE(in.ok());
  WaveletOctree t = MakeOctree();
  // Hit at z = 1.095 (voxel 10), 5 mm before voxel 11's near face: voxel 11 gets
  // p = 0.5 + 0.2 exp(-0.005² / (2σ²)), σ(1.045) = 0.0022 + 0.045 · 0.0055.
  ASSERT_TRUE(in->insert(Image(1, 1, {1.045f}), AtVoxelZero(), t).ok());
  const double sigma = 0.0022 + 0.045 * 0.0055, d = 0.005;
  EXPECT_NEAR(t.voxel({0, 0, 11}).log_odds, Logit(0.5 + 0.2 * std::exp(-d * d / (2.0 * sigma * sigma))), 1e-4);
  EXPECT_EQ(t.voxel({0, 0, 12}).state, VoxelState::kUnknown);
}

// --- One update per voxel per frame ---------------------------------------------------

TEST(DepthFrameOctreeInserterTest, OneUpdatePerVoxelAndOccupiedWinsOverFree) {
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kIdeal;
  // Two pixels 1 mrad apart: both rays cross the same voxels over the first metres.
  auto in = DepthFrameOctreeInserter::Create(NarrowCamera(2, 1000.0), o);
  ASSERT_TRUE(in.ok());
  WaveletOctree t = MakeOctree();
  // Pixel 0 passes through voxel (0, 0, 10) to a hit at z = 2.05 (voxel 20); pixel 1 hits
  // in voxel (0, 0, 10) (z = 1.05, 1 mm off the axis).
  DepthFrameInsertStats st;
  ASSERT_TRUE(in->insert(Image(2, 1, {2.0f, 1.0f}), AtVoxelZero(), t, &st).ok());
  const float l_free = Logit(0.4), l_occ = Logit(0.7);
  EXPECT_NEAR(t.voxel({0, 0, 10}).log_odds, l_occ, 1e-6);  // not l_occ + l_free
  EXPECT_NEAR(t.voxel({0, 0, 0}).log_odds, l_free, 1e-6);  // crossed twice, updated once
  EXPECT_NEAR(t.voxel({0, 0, 20}).log_odds, l_occ, 1e-6);
  EXPECT_EQ(st.voxel_visits, 11 + 21);
  EXPECT_EQ(st.voxels_updated, 21);
}

// --- The room -------------------------------------------------------------------------

DepthCamera RoomCamera() {
  DepthCamera c;
  c.intrinsics = {60.0, 60.0, 39.5, 29.5};  // 80 x 60, about 67° x 53°
  c.width_px = 80;
  c.height_px = 60;
  return c;
}

std::vector<Transform3> RoomPoses() {
  const double pi = 3.14159265358979323846;
  std::vector<Transform3> poses;
  for (int k = 0; k < 4; ++k) poses.push_back(CameraLookingAlong({0.0, 0.0, 1.2}, k * pi / 2.0));
  poses.push_back(CameraLookingAlong({0.3, -0.2, 1.0}, 0.7, 0.5));   // down at the floor
  poses.push_back(CameraLookingAlong({-0.4, 0.3, 1.4}, 2.5, -0.6));  // up at the ceiling
  return poses;
}

int64_t FloorDiv(double v_m) { return static_cast<int64_t>(std::floor(v_m / kVoxelM)); }

struct DenseRef {
  std::map<std::tuple<int64_t, int64_t, int64_t>, double> v;
  void add(int64_t x, int64_t y, int64_t z, double d, double clamp) {
    double& c = v[{x, y, z}];
    c = std::clamp(c + d, -clamp, clamp);
  }
};

TEST(DepthFrameOctreeInserterTest, RoomWallsOccupiedInteriorFreeOutsideUnknown) {
  const RoomBox room;
  const DepthCamera cam = RoomCamera();
  DepthFrameInsertOptions o;
  o.max_free_block_level = 4;
  auto in = DepthFrameOctreeInserter::Create(cam, o);
  // The reference: the same model voxel by voxel (no block), fused into a dense map.
  o.max_free_block_level = 0;
  auto voxels_only = DepthFrameOctreeInserter::Create(cam, o);
  ASSERT_TRUE(in.ok() && voxels_only.ok());
  WaveletOctree t = MakeOctree();
  DenseRef dense;
  int64_t blocks = 0;
  for (const Transform3& T : RoomPoses()) {
    const DepthImage img = RenderRoom(room, cam, T);
    auto up = voxels_only->computeUpdate(img, T, kVoxelM, int64_t{1} << 20);
    ASSERT_TRUE(up.ok());
    ASSERT_TRUE(up->free_blocks.empty());
    for (const VoxelDelta& d : up->voxels) dense.add(d.voxel.x, d.voxel.y, d.voxel.z, d.delta, 7.0);
    DepthFrameInsertStats st;
    ASSERT_TRUE(in->insert(img, T, t, &st).ok());
    blocks += st.free_blocks;
    EXPECT_EQ(st.voxels_updated, static_cast<int64_t>(up->voxels.size()));
  }
  EXPECT_GT(blocks, 0) << "no wholly free block: the hierarchical path was not exercised";

  // The octree equals the dense reference, voxel by voxel, and observes nothing else.
  double max_diff = 0.0;
  for (const auto& [key, value] : dense.v) {
    const auto [x, y, z] = key;
    const VoxelRead r = t.voxel({x, y, z});
    ASSERT_EQ(r.state, VoxelState::kObserved);
    max_diff = std::max(max_diff, std::abs(r.log_odds - value));
  }
  EXPECT_LT(max_diff, 1e-5);
  EXPECT_EQ(t.observedCount(), static_cast<int64_t>(dense.v.size()));

  // Nothing behind the walls: every observed voxel lies in the room's voxels.
  const VoxelBox inside{FloorDiv(room.min_m.x()), FloorDiv(room.min_m.y()), FloorDiv(room.min_m.z()),
                        FloorDiv(room.max_m.x()) + 1, FloorDiv(room.max_m.y()) + 1, FloorDiv(room.max_m.z()) + 1};
  int64_t outside = 0;
  t.forEachObserved([&](const ObservedBlock& b) {
    const VoxelBox bb = b.key.box();
    if (bb.min_x < inside.min_x || bb.min_y < inside.min_y || bb.min_z < inside.min_z || bb.max_x > inside.max_x ||
        bb.max_y > inside.max_y || bb.max_z > inside.max_z)
      ++outside;
  });
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(t.voxel({25, 0, 12}).state, VoxelState::kUnknown);   // 0.5 m behind the +x wall
  EXPECT_EQ(t.voxel({0, -20, 12}).state, VoxelState::kUnknown);  // behind the -y wall
  EXPECT_EQ(t.voxel({0, 0, -3}).state, VoxelState::kUnknown);    // under the floor

  // Each view's centre: the wall voxel it hits is occupied, the voxels from 0.3 m in front
  // of the camera to 0.3 m before the wall are free.
  int64_t wall_checked = 0, free_checked = 0;
  for (const Transform3& T : RoomPoses()) {
    const Eigen::Vector3d c = T.translation_m;
    for (int du = -6; du <= 6; du += 3)
      for (int dv = -6; dv <= 6; dv += 3) {
        const Eigen::Vector3d ray((39.5 + du - 39.5) / 60.0, (29.5 + dv - 29.5) / 60.0, 1.0);
        const Eigen::Vector3d dir = T.rotation * ray.normalized();
        const double r = ExitParameter(room, c, dir);
        const Eigen::Vector3d hit = c + r * dir;
        const VoxelRead wall = t.voxel({FloorDiv(hit.x()), FloorDiv(hit.y()), FloorDiv(hit.z())});
        EXPECT_GT(wall.log_odds, 0.0f) << "hit " << hit.transpose();
        ++wall_checked;
        for (double s = 0.3; s < r - 0.3; s += 0.05) {
          const Eigen::Vector3d p = c + s * dir;
          const VoxelRead f = t.voxel({FloorDiv(p.x()), FloorDiv(p.y()), FloorDiv(p.z())});
          EXPECT_EQ(f.state, VoxelState::kObserved);
          EXPECT_LT(f.log_odds, 0.0f) << "at " << p.transpose();
          ++free_checked;
        }
      }
  }
  std::printf("room: %zu voxels observed, %lld free blocks, max |octree - dense| %.3g, %lld wall and %lld free "
              "voxels checked\n",
              dense.v.size(), static_cast<long long>(blocks), max_diff, static_cast<long long>(wall_checked),
              static_cast<long long>(free_checked));
}

// The dense scratch box, two threads with a box each and the hash table (a frame too large
// for the box) give the same updates, voxel for voxel and block for block.
TEST(DepthFrameOctreeInserterTest, ScratchBoxAndHashTableAgree) {
  const RoomBox room;
  const DepthCamera cam = RoomCamera();
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kGaussian;
  o.max_free_block_level = 4;
  auto box = DepthFrameOctreeInserter::Create(cam, o);
  o.threads = 2;
  auto two_lanes = DepthFrameOctreeInserter::Create(cam, o);
  o.threads = 1;
  o.max_scratch_voxels = 0;
  auto hash = DepthFrameOctreeInserter::Create(cam, o);
  ASSERT_TRUE(box.ok() && two_lanes.ok() && hash.ok());
  auto sorted = [](std::vector<VoxelDelta> v) {
    std::sort(v.begin(), v.end(), [](const VoxelDelta& a, const VoxelDelta& b) {
      return std::tie(a.voxel.x, a.voxel.y, a.voxel.z) < std::tie(b.voxel.x, b.voxel.y, b.voxel.z);
    });
    std::vector<std::tuple<int64_t, int64_t, int64_t, float>> t;
    for (const VoxelDelta& d : v) t.emplace_back(d.voxel.x, d.voxel.y, d.voxel.z, d.delta);
    return t;
  };
  for (const Transform3& T : RoomPoses()) {
    const DepthImage img = RenderRoom(room, cam, T);
    auto a = box->computeUpdate(img, T, kVoxelM, int64_t{1} << 20);
    auto b = hash->computeUpdate(img, T, kVoxelM, int64_t{1} << 20);
    DepthFrameInsertStats st;
    auto c = two_lanes->computeUpdate(img, T, kVoxelM, int64_t{1} << 20, &st);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok());
    EXPECT_FALSE(a->voxels.empty());
    EXPECT_EQ(sorted(a->voxels), sorted(b->voxels));
    EXPECT_EQ(sorted(a->voxels), sorted(c->voxels));
    EXPECT_EQ(st.voxels_updated, static_cast<int64_t>(c->voxels.size()) + st.free_block_voxels);
    EXPECT_EQ(c->free_blocks.size(), a->free_blocks.size());
    ASSERT_EQ(a->free_blocks.size(), b->free_blocks.size());
    for (size_t i = 0; i < a->free_blocks.size(); ++i)
      EXPECT_EQ(std::tie(a->free_blocks[i].level, a->free_blocks[i].x, a->free_blocks[i].y, a->free_blocks[i].z),
                std::tie(b->free_blocks[i].level, b->free_blocks[i].x, b->free_blocks[i].y, b->free_blocks[i].z));
  }
}

TEST(DepthFrameOctreeInserterTest, NoReturnIsDiscardedOrFreeToMaxRange) {
  DepthFrameInsertOptions o;
  o.kind = KinectModelKind::kIdeal;
  o.max_range_m = 2.0;
  auto discard = DepthFrameOctreeInserter::Create(NarrowCamera(1, 500.0), o);
  o.no_return = NoReturnPolicy::kNoImpact;
  auto free = DepthFrameOctreeInserter::Create(NarrowCamera(1, 500.0), o);
  ASSERT_TRUE(discard.ok() && free.ok());
  WaveletOctree a = MakeOctree(), b = MakeOctree();
  ASSERT_TRUE(discard->insert(Image(1, 1, {3.0f}), AtVoxelZero(), a).ok());
  ASSERT_TRUE(free->insert(Image(1, 1, {3.0f}), AtVoxelZero(), b).ok());
  EXPECT_EQ(a.observedCount(), 0);
  // Free to 2 m along the ray: z up to 2.05, voxels 0..20, no occupied voxel.
  EXPECT_EQ(b.observedCount(), 21);
  EXPECT_NEAR(b.voxel({0, 0, 20}).log_odds, Logit(0.4), 1e-6);
  EXPECT_EQ(b.voxel({0, 0, 21}).state, VoxelState::kUnknown);
}

// --- Bad input ------------------------------------------------------------------------

TEST(DepthFrameOctreeInserterTest, BadFramesAreRefusedCountedAndChangeNothing) {
  const RoomBox room;
  const DepthCamera cam = RoomCamera();
  auto in = DepthFrameOctreeInserter::Create(cam, {});
  ASSERT_TRUE(in.ok());
  WaveletOctree t = MakeOctree();
  const Transform3 good = RoomPoses()[0];
  const DepthImage img = RenderRoom(room, cam, good);
  ASSERT_TRUE(in->insert(img, good, t).ok());
  const std::vector<uint8_t> before = t.serialize();

  Transform3 nan_pose = good;
  nan_pose.translation_m.y() = std::numeric_limits<double>::quiet_NaN();
  Status s = in->insert(img, nan_pose, t);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);
  EXPECT_NE(s.error().message.find("pose"), std::string::npos) << s.error().message;

  Transform3 nan_rotation = good;
  nan_rotation.rotation.w() = std::numeric_limits<double>::quiet_NaN();
  s = in->insert(img, nan_rotation, t);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);

  Transform3 not_unit = good;
  not_unit.rotation.coeffs() *= 2.0;
  s = in->insert(img, not_unit, t);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInvalidArgument);

  // 640 x 480 intrinsics' camera, an 80 x 60 image: refused, naming both sizes.
  DepthCamera kinect = cam;
  kinect.width_px = 640;
  kinect.height_px = 480;
  auto big = DepthFrameOctreeInserter::Create(kinect, {});
  ASSERT_TRUE(big.ok());
  s = big->insert(img, good, t);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(s.error().message.find("80x60"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("640x480"), std::string::npos) << s.error().message;
  EXPECT_EQ(big->framesRefused(), 1);

  // An image whose buffer disagrees with its own size.
  DepthImage short_buffer = img;
  short_buffer.depth_m.pop_back();
  s = in->insert(short_buffer, good, t);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kInconsistent);

  // A camera beyond the octree's extent.
  WaveletOctreeOptions small;
  small.voxel_m = kVoxelM;
  small.max_root_level = 8;  // +-12.8 m
  WaveletOctree little(small);
  Transform3 far = good;
  far.translation_m.x() = 11.0;
  s = in->insert(img, far, little);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kOutOfRange);
  EXPECT_EQ(little.observedCount(), 0);

  EXPECT_EQ(in->framesRefused(), 5);
  EXPECT_EQ(in->framesInserted(), 1);
  EXPECT_EQ(t.serialize(), before);
}

TEST(DepthFrameOctreeInserterTest, OptionsAndCameraAreValidated) {
  DepthFrameInsertOptions o;
  o.pixel_stride = 0;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.p_free = 0.6;  // above the prior
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.max_range_m = o.min_range_m;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.max_range_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(o.validate().ok());
  EXPECT_TRUE(DepthFrameInsertOptions{}.validate().ok());
  DepthCamera c = RoomCamera();
  c.intrinsics.fx_px = 0.0;
  EXPECT_FALSE(DepthFrameOctreeInserter::Create(c, {}).ok());
  c = RoomCamera();
  c.width_px = 0;
  EXPECT_FALSE(DepthFrameOctreeInserter::Create(c, {}).ok());
}

}  // namespace
}  // namespace tessera
