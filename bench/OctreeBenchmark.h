#pragma once
// `bench octree`: depth frames of a TUM RGB-D sequence (shared/data/README.md §2) with
// their ground-truth poses into the wavelet octree (wavelet/DepthFrameOctreeInserter.h),
// one frame at a time, against a dense grid.
//
// Timed: DepthFrameOctreeInserter::insert per frame (the rays, the dedupe and the octree
// update; the PNG decode is done before), wall and process CPU time. Memory: the octree's bytesUsed() against a dense
// float grid of the observed voxels' bounding box at the same voxel size. Exactness: a
// dense reference fused from the same model, voxel by voxel (no block), with the same
// clamp, over the first dense_frames frames (the dense box of a long sequence at 2 cm
// would not fit); the octree is compared with it after that many frames, over every
// voxel of the reference's box (log-odds and observed state).
//
// Comparators (bench/OctreeComparator.h): each takes every frame after the inserter, timed
// the same way, and adds an object of its own under its name.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/OctreeComparator.h"
#include "core/Expected.h"
#include "wavelet/DepthFrameOctreeInserter.h"

namespace tessera {

struct OctreeBenchmarkOptions {
  std::string tum_dir;           // associations.txt, camera.yaml and the depth PNGs
  double cell_m = 0.05;          // voxel edge (m)
  int max_frames = 30;           // the first frames of associations.txt; 0: all
  int dense_frames = 30;         // frames in the dense reference (at most the frames run)
  DepthFrameInsertOptions insert;  // pixel stride, range, model
  Status validate() const;
};

// The report: frames, frame_ms_median / p90, bytes_octree, bytes_dense, saved_fraction,
// max_abs_diff (with dense_reference_frames and state_mismatches), and per-frame means of
// the inserter's counters; then one object per comparator.
Expected<nlohmann::ordered_json> RunOctreeBenchmark(const OctreeBenchmarkOptions& o,
                                                    const std::vector<OctreeComparatorFactory>& comparators = {});

}  // namespace tessera
