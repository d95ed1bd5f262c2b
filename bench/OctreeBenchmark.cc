#include "bench/OctreeBenchmark.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bench/BenchClock.h"
#include "bench/MachineDescription.h"
#include "bench/SampleStatistics.h"
#include "components/DepthImageIo.h"

namespace tessera {

namespace {

namespace fs = std::filesystem;

// The dense reference's largest box (voxels): 4 bytes of log-odds and 1 of state each.
constexpr int64_t kMaxDenseVoxels = int64_t{1} << 26;

VoxelBox Extend(const VoxelBox& b, const VoxelKey& v, bool any) {
  if (!any) return {v.x, v.y, v.z, v.x + 1, v.y + 1, v.z + 1};
  return {std::min(b.min_x, v.x), std::min(b.min_y, v.y), std::min(b.min_z, v.z),
          std::max(b.max_x, v.x + 1), std::max(b.max_y, v.y + 1), std::max(b.max_z, v.z + 1)};
}

int64_t Voxels(const VoxelBox& b) { return (b.max_x - b.min_x) * (b.max_y - b.min_y) * (b.max_z - b.min_z); }

struct Frame {
  DepthImage depth;
  Transform3 T_world_camera;
};

// The dense grid of the reference, clamped as UpdateRule::kAddClamped.
struct DenseGrid {
  VoxelBox box;
  std::vector<float> value;
  std::vector<uint8_t> observed;
  size_t index(const VoxelKey& v) const {
    const int64_t w = box.max_x - box.min_x, h = box.max_y - box.min_y;
    return static_cast<size_t>(((v.z - box.min_z) * h + (v.y - box.min_y)) * w + (v.x - box.min_x));
  }
  void add(const VoxelKey& v, float delta, float clamp) {
    const size_t i = index(v);
    value[i] = std::clamp(value[i] + delta, -clamp, clamp);
    observed[i] = 1;
  }
};

}  // namespace

Status OctreeBenchmarkOptions::validate() const {
  if (tum_dir.empty()) return MakeError(ErrorKind::kInvalidArgument, "bench octree needs --tum DIR");
  if (!(std::isfinite(cell_m) && cell_m >= 0.005 && cell_m <= 1.0))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.005, 1] m");
  if (max_frames < 0) return MakeError(ErrorKind::kInvalidArgument, "max_frames must be >= 0");
  if (dense_frames < 0) return MakeError(ErrorKind::kInvalidArgument, "dense_frames must be >= 0");
  return insert.validate();
}

Expected<nlohmann::ordered_json> RunOctreeBenchmark(const OctreeBenchmarkOptions& o,
                                                    const std::vector<OctreeComparatorFactory>& comparators) {
  if (auto s = o.validate(); !s) return s.error();
  const fs::path dir(o.tum_dir);
  auto cam = ReadTumCameraYaml((dir / "camera.yaml").string());
  if (!cam) return cam.error();
  auto assoc = ReadTumAssociations((dir / "associations.txt").string());
  if (!assoc) return assoc.error();
  const size_t n = o.max_frames == 0 ? assoc->size() : std::min(assoc->size(), static_cast<size_t>(o.max_frames));
  if (n == 0) return MakeError(ErrorKind::kInconsistent, (dir / "associations.txt").string() + ": no frames");
  std::vector<Frame> frames;
  for (size_t i = 0; i < n; ++i) {
    const TumFrame& f = (*assoc)[i];
    auto depth = ReadTumDepthPng((dir / f.depth_file).string(), cam->depth_scale, cam->size);
    if (!depth) return depth.error();
    auto pose = MakeTransform3(Eigen::Quaterniond(f.qw, f.qx, f.qy, f.qz), Eigen::Vector3d(f.tx_m, f.ty_m, f.tz_m));
    if (!pose) return pose.error();
    frames.push_back({std::move(*depth), *pose});
  }

  const DepthCamera camera{cam->intrinsics, cam->size.width, cam->size.height};
  auto inserter = DepthFrameOctreeInserter::Create(camera, o.insert);
  if (!inserter) return inserter.error();
  DepthFrameInsertOptions voxel_only = o.insert;
  voxel_only.max_free_block_level = 0;
  auto reference = DepthFrameOctreeInserter::Create(camera, voxel_only);
  if (!reference) return reference.error();
  WaveletOctreeOptions tree_options;
  tree_options.voxel_m = o.cell_m;
  WaveletOctree octree(tree_options);
  const int64_t extent = int64_t{1} << (tree_options.max_root_level - 1);
  const float clamp = tree_options.clamp_log_odds;
  const bool clamped = o.insert.rule == UpdateRule::kAddClamped;
  std::vector<std::unique_ptr<OctreeComparator>> others;
  for (const OctreeComparatorFactory& make : comparators) {
    others.push_back(make());
    if (auto s = others.back()->begin(camera, o.insert, tree_options); !s) return s.error();
  }
  std::vector<std::vector<double>> others_ms(others.size()), others_cpu_ms(others.size());

  // The dense reference's box: a first pass over its frames (not timed).
  const size_t dense_n = std::min(n, static_cast<size_t>(o.dense_frames));
  DenseGrid dense;
  bool any = false;
  for (size_t i = 0; i < dense_n; ++i) {
    auto up = reference->computeUpdate(frames[i].depth, frames[i].T_world_camera, o.cell_m, extent);
    if (!up) return up.error();
    for (const VoxelDelta& d : up->voxels) {
      dense.box = Extend(dense.box, d.voxel, any);
      any = true;
    }
  }
  if (any) {
    if (Voxels(dense.box) > kMaxDenseVoxels)
      return MakeError(ErrorKind::kOutOfRange, "the dense reference of " + std::to_string(dense_n) + " frames needs " +
                                                   std::to_string(Voxels(dense.box)) + " voxels, more than " +
                                                   std::to_string(kMaxDenseVoxels) + ": use fewer --dense-frames");
    dense.value.assign(static_cast<size_t>(Voxels(dense.box)), 0.0f);
    dense.observed.assign(dense.value.size(), 0);
  }

  std::vector<double> frame_ms, frame_cpu_ms;
  DepthFrameInsertStats sum;
  double max_abs_diff = 0.0;
  int64_t state_mismatches = 0;
  for (size_t i = 0; i < n; ++i) {
    DepthFrameInsertStats st;
    const int64_t t0 = BenchMonotonicNs(), cpu0 = ProcessCpuNs();
    if (auto s = inserter->insert(frames[i].depth, frames[i].T_world_camera, octree, &st); !s) return s.error();
    frame_ms.push_back(MsSince(t0));
    frame_cpu_ms.push_back(CpuMsSince(cpu0));
    sum.pixels_sampled += st.pixels_sampled;
    sum.pixels_no_data += st.pixels_no_data;
    sum.pixels_no_return += st.pixels_no_return;
    sum.rays_hit += st.rays_hit;
    sum.voxel_visits += st.voxel_visits;
    sum.voxels_updated += st.voxels_updated;
    sum.voxels_occupied += st.voxels_occupied;
    sum.free_blocks += st.free_blocks;
    sum.free_block_voxels += st.free_block_voxels;
    for (size_t c = 0; c < others.size(); ++c) {
      const int64_t c0 = BenchMonotonicNs(), c_cpu0 = ProcessCpuNs();
      if (auto s = others[c]->insert(frames[i].depth, frames[i].T_world_camera); !s) return s.error();
      others_ms[c].push_back(MsSince(c0));
      others_cpu_ms[c].push_back(CpuMsSince(c_cpu0));
    }
    if (i >= dense_n) continue;
    auto up = reference->computeUpdate(frames[i].depth, frames[i].T_world_camera, o.cell_m, extent);
    if (!up) return up.error();
    for (const VoxelDelta& d : up->voxels) dense.add(d.voxel, d.delta, clamped ? clamp : 1e30f);
    if (i + 1 != dense_n) continue;
    // The octree after the reference's last frame, over every voxel of its box.
    for (int64_t z = dense.box.min_z; z < dense.box.max_z; ++z)
      for (int64_t y = dense.box.min_y; y < dense.box.max_y; ++y)
        for (int64_t x = dense.box.min_x; x < dense.box.max_x; ++x) {
          const VoxelKey v{x, y, z};
          const VoxelRead r = octree.voxel(v);
          const size_t k = dense.index(v);
          max_abs_diff = std::max(max_abs_diff, static_cast<double>(std::abs(r.log_odds - dense.value[k])));
          if ((r.state == VoxelState::kObserved) != (dense.observed[k] != 0)) ++state_mismatches;
        }
  }

  // Memory against a dense float grid of the observed bounding box.
  VoxelBox observed_box;
  bool observed_any = false;
  octree.forEachObserved([&](const ObservedBlock& b) {
    const VoxelBox bb = b.key.box();
    observed_box = Extend(observed_box, {bb.min_x, bb.min_y, bb.min_z}, observed_any);
    observed_any = true;
    observed_box = Extend(observed_box, {bb.max_x - 1, bb.max_y - 1, bb.max_z - 1}, true);
  });
  const double bytes_dense = observed_any ? 4.0 * static_cast<double>(Voxels(observed_box)) : 0.0;
  const double bytes_octree = static_cast<double>(octree.bytesUsed());
  const double frames_d = static_cast<double>(n);

  nlohmann::ordered_json j;
  j["benchmark"] = "octree";
  j["machine"] = MachineDescription();
  j["commit"] = CommitDescription();
  j["tum_dir"] = o.tum_dir;
  j["cell_m"] = o.cell_m;
  j["pixel_stride"] = o.insert.pixel_stride;
  j["image"] = std::to_string(camera.width_px) + "x" + std::to_string(camera.height_px);
  j["model"] = ToString(o.insert.kind);
  j["max_range_m"] = o.insert.max_range_m;
  j["frames"] = n;
  j["frame_ms_median"] = Median(frame_ms);
  j["frame_ms_p90"] = Percentile(frame_ms, 0.9);
  j["frame_ms_max"] = *std::max_element(frame_ms.begin(), frame_ms.end());
  // The process's CPU time per frame (one thread): the work itself on a loaded machine.
  j["frame_cpu_ms_median"] = Median(frame_cpu_ms);
  j["frame_cpu_ms_p90"] = Percentile(frame_cpu_ms, 0.9);
  j["bytes_octree"] = bytes_octree;
  j["bytes_octree_compacted"] = static_cast<double>(octree.compactedBytes());
  j["bytes_dense"] = bytes_dense;
  j["saved_fraction"] = bytes_dense > 0.0 ? 1.0 - bytes_octree / bytes_dense : 0.0;
  j["observed_voxels"] = octree.observedCount();
  j["observed_box_voxels"] = observed_any ? Voxels(observed_box) : 0;
  j["octree_nodes"] = octree.nodeCount();
  j["max_abs_diff"] = max_abs_diff;
  j["state_mismatches"] = state_mismatches;
  j["dense_reference_frames"] = dense_n;
  j["dense_reference_voxels"] = any ? Voxels(dense.box) : 0;
  j["per_frame_mean"] = {
      {"rays_hit", static_cast<double>(sum.rays_hit) / frames_d},
      {"pixels_no_data", static_cast<double>(sum.pixels_no_data) / frames_d},
      {"pixels_no_return", static_cast<double>(sum.pixels_no_return) / frames_d},
      {"voxel_visits", static_cast<double>(sum.voxel_visits) / frames_d},
      {"voxels_updated", static_cast<double>(sum.voxels_updated) / frames_d},
      {"voxels_occupied", static_cast<double>(sum.voxels_occupied) / frames_d},
      {"free_blocks", static_cast<double>(sum.free_blocks) / frames_d},
      {"free_block_voxels", static_cast<double>(sum.free_block_voxels) / frames_d},
  };
  for (size_t c = 0; c < others.size(); ++c) {
    auto figures = others[c]->compare(octree);
    if (!figures) return figures.error();
    nlohmann::ordered_json& row = j[others[c]->name()];
    row["frame_ms_median"] = Median(others_ms[c]);
    row["frame_ms_p90"] = Percentile(others_ms[c], 0.9);
    row["frame_cpu_ms_median"] = Median(others_cpu_ms[c]);
    row["frame_cpu_ms_p90"] = Percentile(others_cpu_ms[c], 0.9);
    for (auto& [key, value] : figures->items()) row[key] = value;
  }
  return j;
}

}  // namespace tessera
