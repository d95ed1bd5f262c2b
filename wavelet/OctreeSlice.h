#pragma once
// The navigation slice: a height band of the wavelet octree (wavelet/WaveletOctree.h)
// flattened into the 2D log-odds grid the rest of the system consumes (core/WorldGrid.h).
//
// Geometry. The grid's cell size is the octree's voxel size and cell (ix, iy) is the
// column of voxels (ix, iy, *): both cover [ix, ix+1) x [iy, iy+1) times voxel_m, so no
// resampling. The band [slice_min_m, slice_max_m) (z up, the octree's world frame)
// holds the voxels whose z extent overlaps it with positive length: voxel z is in the
// band when z voxel_m < slice_max_m and (z+1) voxel_m > slice_min_m. A bound on a voxel
// face (within 1e-9 voxel of it, so 0.3 / 0.1 counts as 3) takes no voxel beyond it.
// Why overlap, not the voxel centre: a voxel that reaches into the band at all may hold
// what the robot's body would hit there, so the band never loses an obstacle to where
// the voxel boundaries fall.
//
// The rule, per column, over the band's observed voxels (unknown voxels take no part):
//   - occupied when one of them is above occupied_threshold_log_odds; value: the
//     largest of their log-odds;
//   - free when there is one and none is above the threshold; value: the largest of
//     their log-odds (<= the threshold);
//   - unknown (WorldGrid::kUnknown, NaN) when the band holds no observed voxel.
// Why the maximum: a column is as blocked as its most occupied voxel (an obstacle at any
// height of the band blocks it; a mean would dilute a table top into the free space
// under it), and a free column's value stays the most cautious of its voxels. Unknown
// voxels stay out of it, so a column seen free at one height and never at the others
// reads free: the band is as free as what was seen of it, the 2D map's own convention.
// The grid's values are the octree's log-odds as stored (its own clamp), so with the
// default threshold 0 a consumer that thresholds the 2D map at p = 0.5 gets the same
// occupied columns; with another threshold a free column may hold a value in ]0, t].
//
// Cost. One forEachObserved walk over the band's voxel box: it descends only into
// observed nodes that meet the band and visits each maximal uniform observed block
// once, writing its value into the columns of its footprint. A wholly free region costs
// its blocks and the output's cells, never its voxels (8^k voxels of a pruned block of
// level k cost its 4^k columns).
//
// Pure: the standard library, core/ and the octree. The octree is read, never written.
#include <cstdint>

#include "core/Expected.h"
#include "core/WorldGrid.h"
#include "wavelet/WaveletOctree.h"

namespace tessera {

struct OctreeSliceOptions {
  // The band, [slice_min_m, slice_max_m) in the octree's world frame (m, z up): a ground
  // robot's body above the floor's voxels by default; set it for the robot.
  double slice_min_m = 0.1;
  double slice_max_m = 1.0;
  // A column is occupied when a voxel of the band is above this (log-odds; 0: p > 0.5).
  float occupied_threshold_log_odds = 0.0f;
  // The grid may hold at most this many cells (chunks of WorldGrid::kChunkCells^2 count
  // whole); a slice beyond it is refused with kOutOfRange rather than allocated.
  int64_t max_cells = int64_t{1} << 26;
  Status validate() const;  // finite band, min < max, |bounds| <= 1e6 m; finite threshold; max_cells >= 1 chunk
};

struct OctreeSlice {
  WorldGrid grid;  // cell size = the octree's voxel size; NaN where unknown; every chunk marked dirty
  int64_t min_voxel_z = 0, max_voxel_z = 0;  // the band's voxels [min, max) (empty when equal)
  int64_t occupied_columns = 0;
  int64_t free_columns = 0;
  int64_t blocks_visited = 0;  // observed blocks and voxels of the octree the walk met
};

// Errors: kInvalidArgument for options that do not validate; kOutOfRange when the slice
// would exceed options.max_cells. A band outside the octree's extent gives an empty grid.
Expected<OctreeSlice> SliceToGrid(const WaveletOctree& octree, const OctreeSliceOptions& options);

}  // namespace tessera
