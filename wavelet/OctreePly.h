#pragma once
// The wavelet octree's occupied voxels as a PLY point cloud (wavelet/WaveletOctree.h), for
// viewers and offline tools: one vertex per exported voxel, at its centre.
//
// Format. "ply", "format ascii 1.0" or "format binary_little_endian 1.0", one comment
// naming the voxel size, level and threshold, "element vertex N" with N the exact count,
// then four float properties x, y, z (m, the octree's world frame) and log_odds; the
// body holds N vertices ordered by z, then y, then x (so equal octrees give equal
// bytes). Binary is IEEE-754 float32 little-endian, 16 bytes a vertex, whatever the
// host; ASCII writes each float with 9 significant digits (it reads back bit for bit).
//
// What is exported. At level L the exported "voxels" are the node-aligned blocks of 2^L
// voxels a side (L = 0: the voxels themselves). A block's value is the largest log-odds
// of its observed voxels (unknown voxels take no part), and it is exported when that
// value is above occupied_threshold_log_odds. Why the maximum, not the mean: a coarse
// export is a conservative picture of the obstacles, as the navigation slice
// (wavelet/OctreeSlice.h) is; a mean would let free space around a thin wall or a pole
// dilute it below the threshold and drop it. With box_m, only blocks whose centre lies in
// [min, max) on every axis are exported (so every point lies in the box); a block's
// value still comes from all of its voxels.
//
// Cost. One forEachObserved walk over the box's voxels (the root's without a box); free
// and unknown space is skipped as the walk's blocks, and only blocks above the threshold
// are collected (a hash table of exported blocks), so memory is the output's, bounded
// by max_vertices. Nothing is written unless the whole export succeeds.
//
// Pure: the standard library, core/ and the octree. The octree is read, never written.
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "core/Expected.h"
#include "wavelet/WaveletOctree.h"

namespace tessera {

enum class PlyFormat { kAscii, kBinaryLittleEndian };

// An axis-aligned box in the octree's world frame (m), half-open on every axis.
struct OctreeExportBox {
  double min_x_m = 0.0, min_y_m = 0.0, min_z_m = 0.0;
  double max_x_m = 0.0, max_y_m = 0.0, max_z_m = 0.0;
};

struct OctreePlyOptions {
  // A block is exported when its largest observed log-odds is above this (0: p > 0.5).
  float occupied_threshold_log_odds = 0.0f;
  // Only blocks whose centre lies in this box; none: the whole octree.
  std::optional<OctreeExportBox> box_m;
  // Blocks of 2^level voxels a side, in [0, WaveletOctree::kMaxRootLevel].
  int level = 0;
  PlyFormat format = PlyFormat::kBinaryLittleEndian;
  // An export of more vertices is refused with kOutOfRange (16 M: 256 MiB of binary body).
  int64_t max_vertices = int64_t{1} << 24;
  // Finite threshold and box (min < max, |bounds| <= 1e6 m), level in range, max_vertices >= 0.
  Status validate() const;
};

struct OctreePlyStats {
  int64_t vertices = 0;
  int64_t blocks_visited = 0;  // observed blocks and voxels of the octree the walk met
};

// Errors: kInvalidArgument for options that do not validate (nothing written);
// kOutOfRange beyond max_vertices (nothing written); kIo when the stream fails.
Expected<OctreePlyStats> WriteOctreePly(const WaveletOctree& octree, const OctreePlyOptions& options,
                                        std::ostream& out);
Expected<std::string> OctreePlyString(const WaveletOctree& octree, const OctreePlyOptions& options,
                                      OctreePlyStats* stats = nullptr);

}  // namespace tessera
