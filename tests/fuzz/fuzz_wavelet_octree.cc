// libFuzzer target for WaveletOctree::Deserialize (wavelet/WaveletOctreeCodec.h). Beyond
// "no crash, no sanitizer report", it checks the loader's promises: an accepted file is
// canonical (serialize() gives back exactly the same bytes), and the loaded tree answers
// reads and takes updates.
//
// Build and run (clang, outside CMake; seeds from make_wavelet_octree_corpus.cc):
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -I. -I/usr/include/eigen3 \
//     tests/fuzz/fuzz_wavelet_octree.cc wavelet/WaveletOctree.cc wavelet/WaveletOctreeCodec.cc \
//     core/Expected.cc -o /tmp/fuzz_wavelet_octree
//   /tmp/fuzz_wavelet_octree -max_total_time=20 /tmp/octree_corpus tests/fuzz/corpus/wavelet_octree
// The checksum is verified after the structure, so inputs with a wrong CRC still
// exercise the whole parser before they are refused.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "wavelet/WaveletOctree.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto tree = tessera::WaveletOctree::Deserialize(std::span<const uint8_t>(data, size));
  if (!tree.ok()) {
    Require(!tree.error().message.empty());
    return 0;
  }
  tessera::WaveletOctree& t = tree.value();
  const std::vector<uint8_t> again = t.serialize();
  Require(again.size() == size && std::equal(again.begin(), again.end(), data));
  Require(t.nodeCount() >= 1);
  Require(t.observedCount() >= 0);
  const tessera::VoxelBox r = t.rootBox();
  // A few reads across the root (values stay finite: coefficients are bounded on load).
  for (int k = 0; k < 16; ++k) {
    const int64_t x = r.min_x + (r.max_x - r.min_x) * k / 16, y = r.min_y + (r.max_y - r.min_y) * (15 - k) / 16,
                  z = r.min_z + (r.max_z - r.min_z) * ((k * 7) % 16) / 16;
    Require(std::isfinite(t.voxel({x, y, z}).log_odds));
  }
  for (int level = 0; level <= t.rootLevel(); ++level) {
    auto b = t.block({level, -1, 0, -1});
    Require(b.ok() && b->observed_voxels <= b->voxels && std::isfinite(b->mean_log_odds));
  }
  int64_t visited = 0;
  t.forEachObserved({-4, -4, -4, 4, 4, 4}, [&](const tessera::ObservedBlock& o) {
    Require(std::isfinite(o.log_odds));
    ++visited;
  });
  Require(visited <= t.observedCount());
  // Updates and maintenance on a loaded tree.
  Require(t.addDelta({0, 0, 0}, 1.0f).ok());
  Require(t.voxel({0, 0, 0}).state == tessera::VoxelState::kObserved);
  Require(t.addBlock({1, -1, -1, -1}, -0.5f, tessera::UpdateRule::kAddClamped).ok());
  const std::vector<tessera::VoxelDelta> batch = {{{r.min_x, r.min_y, r.min_z}, 0.25f}, {{-1, 0, 1}, -2.0f}, {{-1, 0, 1}, 1.0f}};
  Require(t.addDeltas(batch, tessera::UpdateRule::kAddClamped).ok());
  Require(t.prune() == 0);
  t.compact();
  Require(tessera::WaveletOctree::Deserialize(t.serialize()).ok());
  return 0;
}
