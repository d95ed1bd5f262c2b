#include "wavelet/DepthFrameOctreeInserter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "core/Check.h"
#include "wavelet/Morton3.h"

namespace tessera {

namespace {

// Beyond this many σ the Gaussian weight is 0, as in components/KinectModel.cc.
constexpr double kCutoffSigmas = 4.0;
constexpr int kMaxImageSidePx = 16384;

constexpr uint64_t kEmptyKey = ~uint64_t{0};
// Voxel keys pack each axis in 21 bits offset by 2^20 (the largest octree's extent).
constexpr int64_t kKeyOffset = int64_t{1} << 20;


uint64_t Compact(uint64_t v) {
  v &= 0x1249249249249249ull;
  v = (v ^ (v >> 2)) & 0x10C30C30C30C30C3ull;
  v = (v ^ (v >> 4)) & 0x100F00F00F00F00Full;
  v = (v ^ (v >> 8)) & 0x1F0000FF0000FFull;
  v = (v ^ (v >> 16)) & 0x1F00000000FFFFull;
  v = (v ^ (v >> 32)) & 0x1FFFFF;
  return v;
}

uint64_t Encode(int64_t x, int64_t y, int64_t z) {
  return Morton3(static_cast<uint64_t>(x + kKeyOffset), static_cast<uint64_t>(y + kKeyOffset),
                 static_cast<uint64_t>(z + kKeyOffset));
}

VoxelKey Decode(uint64_t code) {
  return {static_cast<int64_t>(Compact(code)) - kKeyOffset, static_cast<int64_t>(Compact(code >> 1)) - kKeyOffset,
          static_cast<int64_t>(Compact(code >> 2)) - kKeyOffset};
}

uint32_t HashOf(uint64_t key, int bits) { return static_cast<uint32_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - bits)); }

}  // namespace

Status DepthCamera::validate() const {
  if (auto s = intrinsics.validate(); !s) return s;
  if (width_px < 1 || height_px < 1 || width_px > kMaxImageSidePx || height_px > kMaxImageSidePx)
    return MakeError(ErrorKind::kInvalidArgument, "camera image size must be 1.." + std::to_string(kMaxImageSidePx) +
                                                      " pixels on a side, got " + std::to_string(width_px) + "x" +
                                                      std::to_string(height_px));
  return OkStatus();
}

Status DepthFrameInsertOptions::validate() const {
  if (kind != KinectModelKind::kIdeal && kind != KinectModelKind::kGaussian && kind != KinectModelKind::kHalfGaussian)
    return MakeError(ErrorKind::kInvalidArgument, "unknown Kinect model kind");
  if (!(p_free > 0.0 && p_free < prior && prior < p_occ && p_occ < 1.0))
    return MakeError(ErrorKind::kInvalidArgument,
                     "depth model levels need 0 < p_free < prior < p_occ < 1, got p_free " + std::to_string(p_free) +
                         ", prior " + std::to_string(prior) + ", p_occ " + std::to_string(p_occ));
  if (no_return != NoReturnPolicy::kDiscard && no_return != NoReturnPolicy::kNoImpact)
    return MakeError(ErrorKind::kInvalidArgument, "unknown no-return policy");
  if (pixel_stride < 1 || pixel_stride > 64)
    return MakeError(ErrorKind::kInvalidArgument,
                     "pixel_stride must be in [1, 64], got " + std::to_string(pixel_stride));
  if (!(std::isfinite(min_range_m) && min_range_m >= 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "min_range_m must be finite and >= 0 m");
  if (!(std::isfinite(max_range_m) && max_range_m > min_range_m && max_range_m <= 100.0))
    return MakeError(ErrorKind::kInvalidArgument, "max_range_m must be in ]min_range_m, 100] m");
  if (max_free_block_level < 0 || max_free_block_level > 8)
    return MakeError(ErrorKind::kInvalidArgument, "max_free_block_level must be in [0, 8]");
  if (max_scratch_voxels < 0 || max_scratch_voxels >= (int64_t{1} << 31))
    return MakeError(ErrorKind::kInvalidArgument, "max_scratch_voxels must be in [0, 2^31[");
  if (threads < 1 || threads > 64) return MakeError(ErrorKind::kInvalidArgument, "threads must be in [1, 64]");
  if (rule != UpdateRule::kAdd && rule != UpdateRule::kAddClamped)
    return MakeError(ErrorKind::kInvalidArgument, "unknown update rule");
  return OkStatus();
}

Expected<DepthFrameOctreeInserter> DepthFrameOctreeInserter::Create(const DepthCamera& camera,
                                                                    const DepthFrameInsertOptions& options) {
  if (auto s = camera.validate(); !s) return s.error();
  if (auto s = options.validate(); !s) return s.error();
  DepthFrameOctreeInserter in;
  in.camera_ = camera;
  in.options_ = options;
  in.l_occ_ = static_cast<float>(LogOddsRelativeToPrior(options.p_occ, options.prior));
  in.l_free_ = static_cast<float>(LogOddsRelativeToPrior(options.p_free, options.prior));
  const PinholeIntrinsics& k = camera.intrinsics;
  for (int u = 0; u < camera.width_px; ++u) in.ray_x_.push_back((u - k.cx_px) / k.fx_px);
  for (int v = 0; v < camera.height_px; ++v) in.ray_y_.push_back((v - k.cy_px) / k.fy_px);
  in.table_bits_ = 16;
  in.slots_.assign(size_t{1} << in.table_bits_, Slot{kEmptyKey, 0.0f});
  return in;
}

Error DepthFrameOctreeInserter::refuse(Error e) {
  ++frames_refused_;
  return e;
}

void DepthFrameOctreeInserter::grow() {
  std::vector<Slot> old;
  old.swap(slots_);
  ++table_bits_;
  slots_.assign(size_t{1} << table_bits_, Slot{kEmptyKey, 0.0f});
  const size_t mask = slots_.size() - 1;
  std::vector<uint32_t> used;
  used.reserve(used_.size() * 2);
  for (uint32_t i : used_) {
    size_t at = HashOf(old[i].key, table_bits_);
    while (slots_[at].key != kEmptyKey) at = (at + 1) & mask;
    slots_[at] = old[i];
    used.push_back(static_cast<uint32_t>(at));
  }
  used_.swap(used);
}

float* DepthFrameOctreeInserter::slotFor(uint64_t key) {
  const size_t mask = slots_.size() - 1;
  size_t at = HashOf(key, table_bits_);
  while (true) {
    Slot& s = slots_[at];
    if (s.key == key) return &s.value;
    if (s.key == kEmptyKey) break;
    at = (at + 1) & mask;
  }
  // Load kept at most 1/2, so probes stay short.
  if ((used_.size() + 1) * 2 > slots_.size()) {
    grow();
    return slotFor(key);
  }
  slots_[at] = Slot{key, -std::numeric_limits<float>::infinity()};
  used_.push_back(static_cast<uint32_t>(at));
  return &slots_[at].value;
}

Expected<DepthFrameUpdate> DepthFrameOctreeInserter::computeUpdate(const DepthImage& depth,
                                                                   const Transform3& T_world_camera, double voxel_m,
                                                                   int64_t max_extent_voxels,
                                                                   DepthFrameInsertStats* stats) {
  if (!(std::isfinite(voxel_m) && voxel_m >= 1e-3 && voxel_m <= 10.0))
    return refuse(MakeError(ErrorKind::kInvalidArgument, "voxel_m must be in [0.001, 10] m"));
  auto pose = MakeTransform3(T_world_camera.rotation, T_world_camera.translation_m);
  if (!pose) return refuse(MakeError(ErrorKind::kInvalidArgument, "depth frame pose refused: " + pose.error().message));
  if (auto s = depth.validate(); !s)
    return refuse(MakeError(ErrorKind::kInconsistent, "depth frame refused: " + s.error().message));
  if (depth.width != camera_.width_px || depth.height != camera_.height_px)
    return refuse(MakeError(ErrorKind::kInconsistent,
                            "depth frame is " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                                " but the camera's intrinsics are for " + std::to_string(camera_.width_px) + "x" +
                                std::to_string(camera_.height_px)));
  const DepthFrameInsertOptions& o = options_;
  const double inv_voxel = 1.0 / voxel_m;
  const Eigen::Vector3d origin = pose->translation_m * inv_voxel;  // voxel units
  // Every ray ends within max_range_m (plus the Gaussian tail behind a hit) of the camera;
  // the frame is refused before tracing if that ball may leave the octree's extent.
  const double max_ray_norm =
      std::sqrt(1.0 + std::max(ray_x_.front() * ray_x_.front(), ray_x_.back() * ray_x_.back()) +
                std::max(ray_y_.front() * ray_y_.front(), ray_y_.back() * ray_y_.back()));
  const double reach_bound_m = o.max_range_m + kCutoffSigmas * KinectDepthSigma(o.max_range_m) * max_ray_norm;
  const int64_t limit = std::min<int64_t>(max_extent_voxels, kKeyOffset);
  const double extent = reach_bound_m * inv_voxel + 2.0;
  if (!(std::abs(origin.x()) + extent < static_cast<double>(limit) &&
        std::abs(origin.y()) + extent < static_cast<double>(limit) &&
        std::abs(origin.z()) + extent < static_cast<double>(limit)))
    return refuse(
        MakeError(ErrorKind::kOutOfRange, "depth frame's camera is too far from the origin for the octree's extent"));

  DepthFrameInsertStats st;
  const Eigen::Matrix3d R = pose->rotation.toRotationMatrix();
  const bool gaussian_rise = o.kind != KinectModelKind::kIdeal;
  const bool gaussian_tail = o.kind == KinectModelKind::kGaussian;
  const float l_free = l_free_, l_occ = l_occ_;
  auto rise = [&](double w) {
    return static_cast<float>(LogOddsRelativeToPrior(o.p_free + (o.p_occ - o.p_free) * w, o.prior));
  };
  auto tail = [&](double w) {
    return static_cast<float>(LogOddsRelativeToPrior(o.prior + (o.p_occ - o.prior) * w, o.prior));
  };
  // The frame's rays, and the box of voxels they can reach (camera and ray ends, plus a
  // margin for rounding at voxel faces).
  rays_.clear();
  const int stride = o.pixel_stride;
  Eigen::Vector3d lo = origin, hi = origin;
  for (int v = 0; v < depth.height; v += stride) {
    for (int u = 0; u < depth.width; u += stride) {
      ++st.pixels_sampled;
      const float z = depth.at(u, v);
      if (!(std::isfinite(z) && z > 0.0f)) {
        ++st.pixels_no_data;
        continue;
      }
      const Eigen::Vector3d ray(ray_x_[static_cast<size_t>(u)], ray_y_[static_cast<size_t>(v)], 1.0);
      const double norm = ray.norm();
      const double range_m = z * norm;
      if (range_m < o.min_range_m) {
        ++st.pixels_below_min;
        continue;
      }
      Ray r;
      r.dir = R * (ray / norm);
      if (range_m >= o.max_range_m) {
        ++st.pixels_no_return;
        if (o.no_return != NoReturnPolicy::kNoImpact) continue;
        r.range_m = r.end_m = o.max_range_m;
        r.hit = false;
        r.sigma_m = 1.0;  // unused
      } else {
        ++st.rays_hit;
        r.range_m = range_m;
        r.sigma_m = KinectDepthSigma(z) * norm;
        r.end_m = gaussian_tail ? range_m + kCutoffSigmas * r.sigma_m : range_m;
        r.hit = true;
      }
      const Eigen::Vector3d end = origin + r.dir * (r.end_m * inv_voxel);
      lo = lo.cwiseMin(end);
      hi = hi.cwiseMax(end);
      rays_.push_back(r);
    }
  }
  constexpr int64_t kMargin = 2;
  const int64_t bx = static_cast<int64_t>(std::floor(lo.x())) - kMargin;
  const int64_t by = static_cast<int64_t>(std::floor(lo.y())) - kMargin;
  const int64_t bz = static_cast<int64_t>(std::floor(lo.z())) - kMargin;
  const int64_t bw = static_cast<int64_t>(std::floor(hi.x())) + kMargin + 1 - bx;
  const int64_t bh = static_cast<int64_t>(std::floor(hi.y())) + kMargin + 1 - by;
  const int64_t bd = static_cast<int64_t>(std::floor(hi.z())) + kMargin + 1 - bz;
  // A dense scratch box where it is small enough (one load and store per crossing), else
  // the hash table (bounded by the voxels touched).
  const bool dense = bw * bh * bd <= o.max_scratch_voxels;
  // Threads split the rays, each with a scratch box of its own (merged below); the hash
  // table has one writer.
  const int lanes = dense ? std::max(1, std::min<int>(o.threads, static_cast<int>(rays_.size() / 1024) + 1)) : 1;
  if (static_cast<int>(lanes_.size()) < lanes) lanes_.resize(static_cast<size_t>(lanes));
  if (dense)
    for (int l = 0; l < lanes; ++l)
      if (static_cast<int64_t>(lanes_[static_cast<size_t>(l)].scratch.size()) < bw * bh * bd)
        lanes_[static_cast<size_t>(l)].scratch.resize(static_cast<size_t>(bw * bh * bd),
                                                      -std::numeric_limits<float>::infinity());

  const double inf = std::numeric_limits<double>::infinity();
  constexpr float kUntouched = -std::numeric_limits<float>::infinity();
  const int64_t ox = static_cast<int64_t>(std::floor(origin.x()));
  const int64_t oy = static_cast<int64_t>(std::floor(origin.y()));
  const int64_t oz = static_cast<int64_t>(std::floor(origin.z()));
  // The rays [begin, end) into one lane.
  auto trace = [&](size_t begin, size_t end, Lane& lane) {
    float* const scratch = lane.scratch.data();  // does not move while the rays are traced
    std::vector<uint32_t>& touched = lane.touched;
    int64_t visits = 0;
    for (size_t r = begin; r < end; ++r) {
      const Ray& ray = rays_[r];
      const Eigen::Vector3d& dir = ray.dir;
      const double range_m = ray.range_m, end_m = ray.end_m;
      const double reach_m = kCutoffSigmas * ray.sigma_m;
      const double inv_two_var = gaussian_rise ? 1.0 / (2.0 * ray.sigma_m * ray.sigma_m) : 0.0;
      int64_t ix = ox, iy = oy, iz = oz;
      const int sx = dir.x() > 0 ? 1 : -1, sy = dir.y() > 0 ? 1 : -1, sz = dir.z() > 0 ? 1 : -1;
      // Ranges along the ray in metres: one voxel step costs voxel_m / |dir|; t? is the range
      // of the next face crossing on that axis.
      const double dx = dir.x() != 0 ? voxel_m / std::abs(dir.x()) : inf;
      const double dy = dir.y() != 0 ? voxel_m / std::abs(dir.y()) : inf;
      const double dz = dir.z() != 0 ? voxel_m / std::abs(dir.z()) : inf;
      double tx = dir.x() > 0 ? (ix + 1 - origin.x()) * dx : dir.x() < 0 ? (origin.x() - ix) * dx : inf;
      double ty = dir.y() > 0 ? (iy + 1 - origin.y()) * dy : dir.y() < 0 ? (origin.y() - iy) * dy : inf;
      double tz = dir.z() > 0 ? (iz + 1 - origin.z()) * dz : dir.z() < 0 ? (origin.z() - iz) * dz : inf;
      // The scratch index of (ix, iy, iz), stepped with it.
      int64_t at = ((iz - bz) * bh + (iy - by)) * bw + (ix - bx);
      const int64_t ax = sx, ay = sy * bw, az = sz * bw * bh;
      auto step = [&] {  // x before y before z on ties
        if (tx <= ty && tx <= tz) {
          ix += sx;
          tx += dx;
          at += ax;
        } else if (ty <= tz) {
          iy += sy;
          ty += dy;
          at += ay;
        } else {
          iz += sz;
          tz += dz;
          at += az;
        }
      };
      auto mark = [&](float value) {
        ++visits;
        if (dense) {
          float& cell = scratch[at];
          if (cell == kUntouched) touched.push_back(static_cast<uint32_t>(at));
          if (value > cell) cell = value;
        } else {
          float* cell = slotFor(Encode(ix, iy, iz));
          if (value > *cell) *cell = value;
        }
      };
      double t0 = 0.0;
      // The free stretch: crossings that end before the Gaussian rise (or the hit) all give
      // l_free, the smallest value of the model, so under the max rule they only mark
      // untouched voxels. Most crossings are here.
      const double free_end = !ray.hit ? inf : gaussian_rise ? range_m - reach_m : range_m;
      bool done = false;
      while (true) {
        const double t1 = std::min({tx, ty, tz});
        if (!(t1 < free_end)) break;
        if (dense) {
          ++visits;
          float& cell = scratch[at];
          if (cell == kUntouched) {
            cell = l_free;
            touched.push_back(static_cast<uint32_t>(at));
          }
        } else {
          mark(l_free);
        }
        if (t1 >= end_m) {
          done = true;
          break;
        }
        step();
        t0 = t1;
      }
      // The rise, the hit voxel and (kGaussian) the tail behind it.
      while (!done) {
        const double t1 = std::min({tx, ty, tz});
        float value;
        if (t1 < range_m) {  // before the hit
          const double d = range_m - t1;
          value = !gaussian_rise || d > reach_m ? l_free : rise(std::exp(-d * d * inv_two_var));
        } else if (t0 < range_m) {  // the hit voxel: range_m in ]t0, t1]
          value = l_occ;
        } else {  // behind the hit: only the Gaussian kind gets here
          const double d = t0 - range_m;
          if (d > reach_m) break;
          value = tail(std::exp(-d * d * inv_two_var));
        }
        if (value != 0.0f) mark(value);
        if (t1 >= end_m) break;
        step();
        t0 = t1;
      }
    }
    lane.visits = visits;
  };
  if (lanes == 1) {
    trace(0, rays_.size(), lanes_[0]);
  } else {
    std::vector<std::thread> workers;
    const size_t per = (rays_.size() + static_cast<size_t>(lanes) - 1) / static_cast<size_t>(lanes);
    for (int l = 1; l < lanes; ++l) {
      const size_t begin = std::min(rays_.size(), per * static_cast<size_t>(l));
      const size_t end = std::min(rays_.size(), per * static_cast<size_t>(l + 1));
      workers.emplace_back(trace, begin, end, std::ref(lanes_[static_cast<size_t>(l)]));
    }
    trace(0, std::min(rays_.size(), per), lanes_[0]);
    for (std::thread& w : workers) w.join();
  }
  // The lanes' maxima into lane 0.
  Lane& merged = lanes_[0];
  st.voxel_visits = merged.visits;
  for (int l = 1; l < lanes; ++l) {
    Lane& lane = lanes_[static_cast<size_t>(l)];
    st.voxel_visits += lane.visits;
    for (uint32_t i : lane.touched) {
      float& into = merged.scratch[i];
      if (into == kUntouched) merged.touched.push_back(i);
      into = std::max(into, lane.scratch[i]);
      lane.scratch[i] = kUntouched;
    }
    lane.touched.clear();
  }

  // Collect, clear the table for the next frame, and merge wholly free blocks.
  DepthFrameUpdate update;
  update.free_delta = l_free;
  std::vector<uint64_t> free_codes;
  auto collect = [&](uint64_t code, float value) {
    if (value > 0.0f) ++st.voxels_occupied;
    if (value == l_free && o.max_free_block_level > 0) free_codes.push_back(code);
    else update.voxels.push_back(VoxelDelta{Decode(code), value});
  };
  update.voxels.reserve(used_.size() + merged.touched.size());
  st.voxels_updated = static_cast<int64_t>(used_.size() + merged.touched.size());
  for (uint32_t i : used_) {
    Slot& s = slots_[i];
    collect(s.key, s.value);
    s.key = kEmptyKey;
  }
  used_.clear();
  for (uint32_t i : merged.touched) {
    const int64_t x = bx + static_cast<int64_t>(i) % bw, y = by + (static_cast<int64_t>(i) / bw) % bh;
    const int64_t z = bz + static_cast<int64_t>(i) / (bw * bh);
    collect(Encode(x, y, z), merged.scratch[i]);
    merged.scratch[i] = -std::numeric_limits<float>::infinity();
  }
  merged.touched.clear();
  std::sort(free_codes.begin(), free_codes.end());
  // Codes are distinct and sorted, so a run of 8^k codes from an aligned one that ends at
  // code + 8^k - 1 holds the whole block. The largest block first.
  for (size_t i = 0; i < free_codes.size();) {
    const uint64_t c = free_codes[i];
    int level = 0;
    for (int k = o.max_free_block_level; k >= 1; --k) {
      const uint64_t n = uint64_t{1} << (3 * k);
      if ((c & (n - 1)) == 0 && i + n - 1 < free_codes.size() && free_codes[i + n - 1] == c + n - 1) {
        level = k;
        break;
      }
    }
    if (level == 0) {
      update.voxels.push_back(VoxelDelta{Decode(c), l_free});
      ++i;
      continue;
    }
    const VoxelKey first = Decode(c);
    update.free_blocks.push_back(BlockKey{level, first.x >> level, first.y >> level, first.z >> level});
    const size_t n = size_t{1} << (3 * level);
    ++st.free_blocks;
    st.free_block_voxels += static_cast<int64_t>(n);
    i += n;
  }
  if (stats != nullptr) *stats = st;
  return update;
}

Status DepthFrameOctreeInserter::insert(const DepthImage& depth, const Transform3& T_world_camera,
                                        WaveletOctree& octree, DepthFrameInsertStats* stats) {
  const int64_t limit = int64_t{1} << (octree.options().max_root_level - 1);
  auto update = computeUpdate(depth, T_world_camera, octree.options().voxel_m, limit, stats);
  if (!update) return update.error();
  // Within the extent (checked above) and finite, so neither call can refuse: the octree
  // is never left half-updated.
  Status s = octree.addDeltas(update->voxels, options_.rule);
  TESSERA_CHECK(s.ok());
  for (const BlockKey& b : update->free_blocks) {
    s = octree.addBlock(b, update->free_delta, options_.rule);
    TESSERA_CHECK(s.ok());
  }
  ++frames_inserted_;
  return OkStatus();
}

}  // namespace tessera
