// Writes the seed files of tests/fuzz/corpus/wavelet_octree/ (small serialized octrees,
// one per shape of tree the loader must handle). Not part of the build:
//   g++ -std=c++20 -I. tests/fuzz/make_wavelet_octree_corpus.cc wavelet/WaveletOctree.cc \
//     wavelet/WaveletOctreeCodec.cc core/Expected.cc -lz -o /tmp/make_wavelet_octree_corpus
//   /tmp/make_wavelet_octree_corpus tests/fuzz/corpus/wavelet_octree
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "wavelet/WaveletOctree.h"

namespace {

bool Write(const std::string& dir, const char* name, const tessera::WaveletOctree& t) {
  const std::vector<uint8_t> b = t.serialize();
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  bool ok = true;
  tessera::WaveletOctree empty;
  ok &= Write(dir, "empty", empty);

  tessera::WaveletOctree one;
  ok &= one.addDelta({0, 0, 0}, 1.5f).ok();
  ok &= Write(dir, "one_voxel", one);

  // The 2x2x2 hand case (a level-1 node with unknown voxels).
  tessera::WaveletOctree cube;
  ok &= cube.addPatch({0, 0, 0, 2, 2, 2}, std::vector<float>{8, 10, 9, 5, 0, 0, 4, 4}).ok();
  ok &= Write(dir, "two_cubed", cube);

  // Growth in every direction, a pruned uniform observed block, an observed zero.
  tessera::WaveletOctree spread(tessera::WaveletOctreeOptions{0.1, 12, 3.5f});
  ok &= spread.addDelta({-300, 17, 40}, -2.0f).ok();
  ok &= spread.addDelta({250, -90, -7}, 3.0f).ok();
  ok &= spread.addBlock({4, -2, -2, -2}, -3.5f, tessera::UpdateRule::kAddClamped).ok();
  ok &= spread.addDelta({-20, -20, -20}, 0.5f).ok();
  ok &= spread.addDelta({9, 9, 9}, 1.0f).ok();
  ok &= spread.addDelta({9, 9, 9}, -1.0f).ok();
  ok &= Write(dir, "spread", spread);

  // A box with faces cutting blocks (mixed node shapes, as a depth frame leaves them).
  tessera::WaveletOctree box;
  ok &= box.addBox({1, -3, 2, 13, 6, 9}, -0.7f).ok();
  ok &= box.addBox({5, 0, 4, 7, 2, 6}, 2.0f, tessera::UpdateRule::kAddClamped).ok();
  ok &= Write(dir, "box", box);
  if (!ok) {
    std::fprintf(stderr, "could not write the corpus\n");
    return 1;
  }
  return 0;
}
