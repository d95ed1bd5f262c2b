#include "wavelet/OctreeSlice.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace tessera {

namespace {

constexpr double kMaxAbsSliceBoundM = 1e6;
// A bound this close to a voxel face (in voxels) is on it: 0.3 / 0.1 is 2.9999999999999996.
constexpr double kFaceToleranceVoxels = 1e-9;

double SnapToFace(double voxels) {
  const double r = std::round(voxels);
  return std::abs(voxels - r) <= kFaceToleranceVoxels * std::max(1.0, std::abs(r)) ? r : voxels;
}

int64_t FloorDivChunk(int64_t a) {
  const int64_t n = WorldGrid::kChunkCells;
  return a >= 0 ? a / n : -((-a + n - 1) / n);
}

}  // namespace

Status OctreeSliceOptions::validate() const {
  if (!std::isfinite(slice_min_m) || !std::isfinite(slice_max_m) || std::abs(slice_min_m) > kMaxAbsSliceBoundM ||
      std::abs(slice_max_m) > kMaxAbsSliceBoundM)
    return MakeError(ErrorKind::kInvalidArgument, "slice_min_m and slice_max_m must be finite and within +-1e6 m");
  if (!(slice_min_m < slice_max_m))
    return MakeError(ErrorKind::kInvalidArgument, "slice_min_m (" + std::to_string(slice_min_m) + ") must be below " +
                                                      "slice_max_m (" + std::to_string(slice_max_m) + ")");
  if (!std::isfinite(occupied_threshold_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "occupied_threshold_log_odds must be finite");
  if (max_cells < int64_t{WorldGrid::kChunkCells} * WorldGrid::kChunkCells)
    return MakeError(ErrorKind::kInvalidArgument, "max_cells must hold at least one chunk (" +
                                                      std::to_string(WorldGrid::kChunkCells * WorldGrid::kChunkCells) +
                                                      " cells)");
  return OkStatus();
}

Expected<OctreeSlice> SliceToGrid(const WaveletOctree& octree, const OctreeSliceOptions& options) {
  if (Status s = options.validate(); !s.ok()) return s.error();
  const double voxel_m = octree.options().voxel_m;
  const VoxelBox root = octree.rootBox();
  // The band's voxels (see the header), clipped to the root in double before the cast:
  // nothing is observed outside it.
  const double lo = std::floor(SnapToFace(options.slice_min_m / voxel_m));
  const double hi = std::ceil(SnapToFace(options.slice_max_m / voxel_m));
  const auto root_z0 = static_cast<double>(root.min_z), root_z1 = static_cast<double>(root.max_z);
  const auto z0 = static_cast<int64_t>(std::clamp(lo, root_z0, root_z1));
  const auto z1 = static_cast<int64_t>(std::clamp(hi, root_z0, root_z1));

  OctreeSlice out{WorldGrid(voxel_m), z0, z1};
  if (z0 >= z1) return out;
  const VoxelBox band{root.min_x, root.min_y, z0, root.max_x, root.max_y, z1};
  const int64_t max_chunks = options.max_cells / (int64_t{WorldGrid::kChunkCells} * WorldGrid::kChunkCells);
  const int64_t n = WorldGrid::kChunkCells;
  bool too_large = false;

  octree.forEachObserved(band, [&](const ObservedBlock& b) {
    if (too_large) return;
    ++out.blocks_visited;
    const VoxelBox bb = b.key.box();
    const int64_t cx0 = FloorDivChunk(bb.min_x), cx1 = FloorDivChunk(bb.max_x - 1);
    const int64_t cy0 = FloorDivChunk(bb.min_y), cy1 = FloorDivChunk(bb.max_y - 1);
    if ((cx1 - cx0 + 1) * (cy1 - cy0 + 1) > max_chunks) {
      too_large = true;
      return;
    }
    for (int64_t cy = cy0; cy <= cy1; ++cy)
      for (int64_t cx = cx0; cx <= cx1; ++cx) {
        WorldGrid::Chunk& c = out.grid.chunk({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
        if (static_cast<int64_t>(out.grid.chunkCount()) > max_chunks) {
          too_large = true;
          return;
        }
        const int64_t x0 = std::max(bb.min_x, cx * n), x1 = std::min(bb.max_x, (cx + 1) * n);
        const int64_t y0 = std::max(bb.min_y, cy * n), y1 = std::min(bb.max_y, (cy + 1) * n);
        for (int64_t y = y0; y < y1; ++y) {
          float* row = c.data() + (y - cy * n) * n;
          for (int64_t x = x0; x < x1; ++x) {
            float& v = row[x - cx * n];
            if (!(v >= b.log_odds)) v = b.log_odds;  // NaN (unknown) or below: the block's value
          }
        }
      }
  });
  if (too_large)
    return MakeError(ErrorKind::kOutOfRange, "the slice would cover more than max_cells (" +
                                                 std::to_string(options.max_cells) + ") cells");

  std::vector<ChunkKey> keys;
  out.grid.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
    keys.push_back(k);
    for (const float v : c) {
      if (std::isnan(v)) continue;
      if (v > options.occupied_threshold_log_odds)
        ++out.occupied_columns;
      else
        ++out.free_columns;
    }
  });
  for (const ChunkKey& k : keys) out.grid.markDirty(k);
  return out;
}

}  // namespace tessera
