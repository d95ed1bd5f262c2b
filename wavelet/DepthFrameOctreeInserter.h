#pragma once
// One depth frame into the wavelet octree (docs/models.md §4-5; papers 001 and 002).
//
// Model. Every valid pixel (every pixel_stride-th in u and v) is a ray from the camera
// centre through the pixel's centre, to the point at the measured depth z (the point's
// camera-frame z, not its ray length). Along the ray the thesis's 1D inverse model of
// components/KinectModel.h, with the voxels the ray crosses as its radial cells: a voxel
// the ray crosses over ]t0, t1] (metres along the ray) gets
//   - l_occ when the hit range r lies in ]t0, t1] (the hit voxel);
//   - before the hit (t1 < r): l_free, or with a Gaussian kind the rise toward l_occ of
//     FillKinectBeam, w = exp(-d²/2σ²), d = r - t1, cut at d > 4σ;
//   - behind the hit: nothing (ideal, half-Gaussian: unknown stays unknown), or for
//     kGaussian the decay to the prior, d = t0 - r, cut at 4σ;
// with σ = KinectDepthSigma(z) · r / z (Table 5.1 is noise on depth; the ray stretches
// it). Levels in log-odds relative to the prior (LogOddsRelativeToPrior). A ray of range
// r < min_range_m is dropped; r >= max_range_m is no return: dropped, or with
// NoReturnPolicy::kNoImpact free up to max_range_m.
//
// One update per voxel per frame (the overlapping-cell rule, paper 002 §4.4, in 3D). Many
// rays cross one voxel, most of all near the camera (the line-drawing bias of paper 000
// §III); summing them would weight a voxel by how many pixels see it. Instead the frame's
// update of a voxel is the largest value any of its rays gives it: occupied wins over free
// (a corner or grazing wall hit by one ray is never cleared by its neighbour's free
// space), and among free values the one nearest the surface (the Gaussian rise) wins,
// the cautious side. Values 0 are "nothing said" and take no part.
//
// Hierarchy (optional, max_free_block_level > 0). Free voxels are grouped into node-aligned
// blocks; a block of level 1..max_free_block_level all of whose voxels take exactly l_free
// this frame is updated by one WaveletOctree::addBlock (its details untouched), the rest by
// one Morton-sorted addDeltas batch. Both give each voxel the same delta, so the result
// equals the voxel-by-voxel update up to float rounding. The rays are still traced voxel
// by voxel (the dedupe needs them).
//
// Dedupe storage: a dense scratch box over the frame's reach (one load and store per
// crossing) when it holds at most max_scratch_voxels, else a hash table; same result.
//
// Bad frames (non-finite or non-unit pose, image of the wrong size, invalid image) are
// refused with an error before anything is written, and counted (framesRefused()).
// Pure: core/, tf/Transform3.h, components/KinectModel.h and wavelet/ only.
#include <cstdint>
#include <vector>

#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "core/Expected.h"
#include "tf/Transform3.h"
#include "wavelet/WaveletOctree.h"

namespace tessera {

// The depth camera: intrinsics and the image size they belong to. Camera frame as TUM
// and ROS optical frames: x right, y down, z forward along the optical axis.
struct DepthCamera {
  PinholeIntrinsics intrinsics;
  int width_px = 640;
  int height_px = 480;
  Status validate() const;  // intrinsics valid, sizes in [1, 16384]
};

struct DepthFrameInsertOptions {
  KinectModelKind kind = KinectModelKind::kHalfGaussian;
  double p_occ = 0.7;   // p(m | z) at the hit (KinectModelOptions' levels)
  double p_free = 0.4;  // between the camera and the hit
  double prior = 0.5;   // p(m); needs 0 < p_free < prior < p_occ < 1
  NoReturnPolicy no_return = NoReturnPolicy::kDiscard;
  int pixel_stride = 1;         // every n-th pixel in u and in v, n in [1, 64]
  double min_range_m = 0.5;     // rays shorter than this (m, along the ray) are dropped
  double max_range_m = 6.0;     // rays at or beyond this (m, along the ray) are no return; in ]min_range_m, 100]
  // Wholly free blocks up to 2^level voxels a side go in one addBlock each; 0: every voxel in
  // the one batch. 0 by default: each addBlock is a walk from the root that rounds the
  // coarse coefficients once more, and the octree update is not the frame's cost (the
  // rays are), so the batch alone is as fast and closer to the exact sum.
  int max_free_block_level = 0;
  UpdateRule rule = UpdateRule::kAddClamped;  // the octree's clamp (options().clamp_log_odds) with kAddClamped
  // A frame whose rays fit a box of at most this many voxels is deduped in a dense scratch
  // box (4 bytes a voxel, kept between frames); a larger one in a hash table of the voxels
  // it touches (slower). In [0, 2^31[.
  int64_t max_scratch_voxels = int64_t{1} << 25;
  // Threads tracing the rays of a frame (the scratch box path only; each holds a box of
  // its own), in [1, 64]. The update does not depend on it.
  int threads = 1;
  Status validate() const;
};

struct DepthFrameInsertStats {
  int64_t pixels_sampled = 0;     // pixels on the stride grid
  int64_t pixels_no_data = 0;     // NaN, infinite, zero or negative depth
  int64_t pixels_below_min = 0;   // ray range below min_range_m
  int64_t pixels_no_return = 0;   // ray range at or beyond max_range_m
  int64_t rays_hit = 0;           // rays with a hit voxel
  int64_t voxel_visits = 0;       // ray-voxel crossings with a non-zero value
  int64_t voxels_updated = 0;     // distinct voxels the frame updates (blocks' voxels included)
  int64_t voxels_occupied = 0;    // of those, with a positive update
  int64_t free_blocks = 0;        // blocks of level >= 1 updated whole
  int64_t free_block_voxels = 0;  // voxels inside them
};

// A frame's updates after the dedupe: single voxels (in no particular order) and whole
// blocks; each voxel the frame updates is in exactly one of them.
struct DepthFrameUpdate {
  std::vector<VoxelDelta> voxels;
  std::vector<BlockKey> free_blocks;  // each takes free_delta on every voxel
  float free_delta = 0.0f;
};

class DepthFrameOctreeInserter {
 public:
  static Expected<DepthFrameOctreeInserter> Create(const DepthCamera& camera, const DepthFrameInsertOptions& options);

  const DepthCamera& camera() const { return camera_; }
  const DepthFrameInsertOptions& options() const { return options_; }
  float occupiedLogOdds() const { return l_occ_; }
  float freeLogOdds() const { return l_free_; }

  // The frame's updates for voxels of voxel_m (> 0), nothing written. Errors (counted in
  // framesRefused()): kInvalidArgument for a pose that is not finite or not a unit
  // quaternion (within kUnitQuaternionSquaredNormTolerance), or a voxel_m out of
  // [1e-3, 10] m; kInconsistent for an image that is not valid or not of the camera's
  // size; kOutOfRange when the frame reaches beyond max_extent_voxels of the origin.
  Expected<DepthFrameUpdate> computeUpdate(const DepthImage& depth, const Transform3& T_world_camera, double voxel_m,
                                           int64_t max_extent_voxels, DepthFrameInsertStats* stats = nullptr);

  // computeUpdate with the octree's voxel size and extent, then the octree update. A
  // refused frame leaves the octree unchanged.
  Status insert(const DepthImage& depth, const Transform3& T_world_camera, WaveletOctree& octree,
                DepthFrameInsertStats* stats = nullptr);

  int64_t framesInserted() const { return frames_inserted_; }
  int64_t framesRefused() const { return frames_refused_; }

 private:
  DepthFrameOctreeInserter() = default;
  Error refuse(Error e);  // counts the refusal
  // Open addressing on packed voxel keys, kept between frames so that a frame allocates
  // nothing once the table has grown to the frame's size.
  struct Slot {
    uint64_t key;
    float value;
  };
  float* slotFor(uint64_t key);  // inserts with value -inf when absent
  void grow();

  DepthCamera camera_;
  DepthFrameInsertOptions options_;
  float l_occ_ = 0.0f, l_free_ = 0.0f;
  std::vector<double> ray_x_, ray_y_;  // per column / row: (u - cx)/fx, (v - cy)/fy
  struct Ray {
    Eigen::Vector3d dir;  // world, unit
    double range_m;       // to the hit, or max_range_m for a free ray
    double end_m;         // where its trace ends
    double sigma_m;       // along the ray
    bool hit;
  };
  std::vector<Ray> rays_;        // this frame's, kept for the capacity
  struct Lane {  // one thread's dedupe
    std::vector<float> scratch;    // the dense box, -inf where untouched
    std::vector<uint32_t> touched;  // its touched indices this frame
    int64_t visits = 0;
  };
  std::vector<Lane> lanes_{1};
  std::vector<Slot> slots_;
  std::vector<uint32_t> used_;  // slots holding a key this frame
  int table_bits_ = 0;
  int64_t frames_inserted_ = 0;
  int64_t frames_refused_ = 0;
};

}  // namespace tessera
