#pragma once
// A comparator of `bench octree` (bench/OctreeBenchmark.h): another 3D map fed the same
// frames, timed per frame as the inserter is, and read against the wavelet octree after
// the last frame. Implementations live in libraries of their own (bench/
// OctomapOctreeComparator.h), so that `tessera` links none of them.
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "core/Expected.h"
#include "wavelet/DepthFrameOctreeInserter.h"
#include "wavelet/WaveletOctree.h"

namespace tessera {

class OctreeComparator {
 public:
  virtual ~OctreeComparator() = default;
  virtual std::string name() const = 0;  // its key in the report
  // Before the first frame: the camera, the inserter's options and the octree's.
  virtual Status begin(const DepthCamera& camera, const DepthFrameInsertOptions& insert,
                       const WaveletOctreeOptions& tree) = 0;
  // One frame from its depth image (decoded, not timed) and pose: the benchmark times this
  // call as it times DepthFrameOctreeInserter::insert.
  virtual Status insert(const DepthImage& depth, const Transform3& T_world_camera) = 0;
  // After the last frame: its figures against the wavelet octree fed the same frames (the
  // benchmark puts the frame times before them, wall and CPU, median and p90).
  virtual Expected<nlohmann::ordered_json> compare(const WaveletOctree& octree) = 0;
};

using OctreeComparatorFactory = std::function<std::unique_ptr<OctreeComparator>()>;

}  // namespace tessera
