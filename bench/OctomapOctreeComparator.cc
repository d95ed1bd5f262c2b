#include "bench/OctomapOctreeComparator.h"

#include <octomap/octomap.h>

#include <cmath>
#include <string>

namespace tessera {

namespace {

double Probability(double log_odds) { return 1.0 / (1.0 + std::exp(-log_odds)); }

// The pixels' rays in the camera frame, z = 1: the inserter's (u - cx)/fx, (v - cy)/fy.
struct PixelRays {
  std::vector<double> x, y;
};

PixelRays MakePixelRays(const DepthCamera& camera) {
  PixelRays r;
  const PinholeIntrinsics& k = camera.intrinsics;
  for (int u = 0; u < camera.width_px; ++u) r.x.push_back((u - k.cx_px) / k.fx_px);
  for (int v = 0; v < camera.height_px; ++v) r.y.push_back((v - k.cy_px) / k.fy_px);
  return r;
}

// Calls emit(world point) for every point of the frame, by the inserter's rules.
template <typename Emit>
void ForEachWorldPoint(const PixelRays& rays, const DepthFrameInsertOptions& o, const DepthImage& depth,
                       const Transform3& T_world_camera, Emit&& emit) {
  const bool keep_no_return = o.no_return == NoReturnPolicy::kNoImpact;
  for (int v = 0; v < depth.height; v += o.pixel_stride) {
    for (int u = 0; u < depth.width; u += o.pixel_stride) {
      const float z = depth.at(u, v);
      if (!(std::isfinite(z) && z > 0.0f)) continue;
      const Eigen::Vector3d ray(rays.x[static_cast<size_t>(u)], rays.y[static_cast<size_t>(v)], 1.0);
      const double range_m = z * ray.norm();
      if (range_m < o.min_range_m) continue;
      if (range_m >= o.max_range_m && !keep_no_return) continue;
      emit(T_world_camera * (ray * static_cast<double>(z)));
    }
  }
}

class OctomapOctreeComparator final : public OctreeComparator {
 public:
  std::string name() const override { return "octomap"; }

  Status begin(const DepthCamera& camera, const DepthFrameInsertOptions& insert,
               const WaveletOctreeOptions& tree) override {
    if (auto s = camera.validate(); !s) return s;
    // The inserter's levels, as it computes them from the options.
    auto inserter = DepthFrameOctreeInserter::Create(camera, insert);
    if (!inserter) return inserter.error();
    camera_ = camera;
    insert_ = insert;
    rays_ = MakePixelRays(camera);
    tree_ = std::make_unique<octomap::OcTree>(tree.voxel_m);
    tree_->setProbHit(Probability(inserter->occupiedLogOdds()));
    tree_->setProbMiss(Probability(inserter->freeLogOdds()));
    const bool clamped = insert.rule == UpdateRule::kAddClamped;
    // Without a clamp the widest the API allows: logodds(0) = -inf, logodds(1) = +inf.
    tree_->setClampingThresMin(clamped ? Probability(-tree.clamp_log_odds) : 0.0);
    tree_->setClampingThresMax(clamped ? Probability(tree.clamp_log_odds) : 1.0);
    return OkStatus();
  }

  Status insert(const DepthImage& depth, const Transform3& T_world_camera) override {
    if (!tree_) return MakeError(ErrorKind::kInconsistent, "octomap comparator: insert before begin");
    if (depth.width != camera_.width_px || depth.height != camera_.height_px || !depth.validate())
      return MakeError(ErrorKind::kInconsistent, "octomap comparator: depth frame does not match the camera");
    cloud_.clear();
    ForEachWorldPoint(rays_, insert_, depth, T_world_camera, [&](const Eigen::Vector3d& p) {
      cloud_.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    });
    const Eigen::Vector3d& c = T_world_camera.translation_m;
    // kDiscard: the cloud holds no ray at or beyond max_range_m; whole beams.
    const double max_range_m = insert_.no_return == NoReturnPolicy::kNoImpact ? insert_.max_range_m : -1.0;
    tree_->insertPointCloud(cloud_, octomap::point3d(static_cast<float>(c.x()), static_cast<float>(c.y()),
                                                     static_cast<float>(c.z())),
                            max_range_m);
    return OkStatus();
  }

  Expected<nlohmann::ordered_json> compare(const WaveletOctree& octree) override {
    if (!tree_) return MakeError(ErrorKind::kInconsistent, "octomap comparator: compare before begin");
    const double cell_m = octree.options().voxel_m;
    int64_t both = 0, agree = 0, only_tessera = 0, only_octomap = 0;
    octree.forEachObserved([&](const ObservedBlock& b) {
      const VoxelBox box = b.key.box();
      const bool occupied = b.log_odds > 0.0f;
      for (int64_t z = box.min_z; z < box.max_z; ++z)
        for (int64_t y = box.min_y; y < box.max_y; ++y)
          for (int64_t x = box.min_x; x < box.max_x; ++x) {
            const octomap::OcTreeNode* n = tree_->search((x + 0.5) * cell_m, (y + 0.5) * cell_m, (z + 0.5) * cell_m);
            if (n == nullptr) {
              ++only_tessera;
              continue;
            }
            ++both;
            if ((n->getLogOdds() > 0.0f) == occupied) ++agree;
          }
    });
    for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
      const double half = 0.5 * it.getSize();
      const octomap::point3d p = it.getCoordinate();
      const int64_t n = std::llround(it.getSize() / cell_m);
      const int64_t x0 = std::llround((p.x() - half) / cell_m), y0 = std::llround((p.y() - half) / cell_m),
                    z0 = std::llround((p.z() - half) / cell_m);
      for (int64_t z = z0; z < z0 + n; ++z)
        for (int64_t y = y0; y < y0 + n; ++y)
          for (int64_t x = x0; x < x0 + n; ++x)
            if (octree.voxel({x, y, z}).state != VoxelState::kObserved) ++only_octomap;
    }
    nlohmann::ordered_json j;
    j["bytes"] = static_cast<double>(tree_->memoryUsage());
    j["nodes"] = tree_->size();
    j["class_agreement"] = both > 0 ? static_cast<double>(agree) / static_cast<double>(both) : 0.0;
    j["both_observed"] = both;
    j["observed_only_tessera"] = only_tessera;
    j["observed_only_octomap"] = only_octomap;
    return j;
  }

 private:
  DepthCamera camera_;
  DepthFrameInsertOptions insert_;
  PixelRays rays_;
  std::unique_ptr<octomap::OcTree> tree_;
  octomap::Pointcloud cloud_;
};

}  // namespace

std::unique_ptr<OctreeComparator> MakeOctomapOctreeComparator() { return std::make_unique<OctomapOctreeComparator>(); }

std::vector<Eigen::Vector3d> DepthFrameWorldPoints(const DepthCamera& camera, const DepthFrameInsertOptions& insert,
                                                   const DepthImage& depth, const Transform3& T_world_camera) {
  std::vector<Eigen::Vector3d> points;
  ForEachWorldPoint(MakePixelRays(camera), insert, depth, T_world_camera,
                    [&](const Eigen::Vector3d& p) { points.push_back(p); });
  return points;
}

}  // namespace tessera
