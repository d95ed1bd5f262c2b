#pragma once
// The analytic room of DepthRoomRenderer.h fused into a wavelet octree of 0.1 m voxels from
// six views (four level ones from the centre at 1.2 m, one down at the floor, one up at
// the ceiling), for the tests of what reads the octree.
#include <vector>

#include "wavelet/DepthFrameOctreeInserter.h"
#include "wavelet/DepthRoomRenderer.h"
#include "wavelet/WaveletOctree.h"

namespace tessera::testing {

constexpr double kFusedRoomVoxelM = 0.1;

inline DepthCamera FusedRoomCamera() {
  DepthCamera c;
  c.intrinsics = {60.0, 60.0, 39.5, 29.5};  // 80 x 60, about 67° x 53°
  c.width_px = 80;
  c.height_px = 60;
  return c;
}

inline std::vector<Transform3> FusedRoomPoses() {
  const double pi = 3.14159265358979323846;
  std::vector<Transform3> poses;
  for (int k = 0; k < 4; ++k) poses.push_back(CameraLookingAlong({0.0, 0.0, 1.2}, k * pi / 2.0));
  poses.push_back(CameraLookingAlong({0.3, -0.2, 1.0}, 0.7, 0.5));
  poses.push_back(CameraLookingAlong({-0.4, 0.3, 1.4}, 2.5, -0.6));
  return poses;
}

// Empty (no voxel observed) when a frame is refused, which the caller's checks then show.
inline WaveletOctree FuseRoom(const RoomBox& room = {}) {
  WaveletOctreeOptions o;
  o.voxel_m = kFusedRoomVoxelM;
  WaveletOctree tree(o);
  DepthFrameInsertOptions io;
  io.max_free_block_level = 4;  // wholly free blocks in one update: larger pruned blocks to walk
  auto in = DepthFrameOctreeInserter::Create(FusedRoomCamera(), io);
  if (!in.ok()) return tree;
  for (const Transform3& T : FusedRoomPoses())
    if (!in->insert(RenderRoom(room, FusedRoomCamera(), T), T, tree).ok()) return WaveletOctree(o);
  return tree;
}

}  // namespace tessera::testing
