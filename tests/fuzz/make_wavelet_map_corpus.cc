// Writes the seed files of tests/fuzz/corpus/wavelet_map/ (small serialized maps, one
// per shape of tree the loader must handle). Not part of the build:
//   g++ -std=c++20 -I. -I/usr/include/eigen3 tests/fuzz/make_wavelet_map_corpus.cc wavelet/*.cc \
//     core/Expected.cc core/PolarModel.cc core/WorldGrid.cc -lz -o /tmp/make_wavelet_map_corpus
//   /tmp/make_wavelet_map_corpus tests/fuzz/corpus/wavelet_map
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "wavelet/WaveletMap.h"

namespace {

bool Write(const std::string& dir, const char* name, const tessera::WaveletMap& m) {
  const std::vector<uint8_t> b = m.serialize();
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
  tessera::WaveletMap empty;
  ok &= Write(dir, "empty", empty);

  tessera::WaveletMap one;
  ok &= one.addDelta(0, 0, 1.5f).ok();
  ok &= Write(dir, "one_cell", one);

  // A 2x2 and a 4x4 hand case (fine nodes, level-2 observed bits).
  tessera::WaveletMap four;
  const float v[16] = {1, 3, 5, 7, 2, 2, 6, 6, 0, 4, 8, 8, 4, 0, 8, 0};
  ok &= four.addPatch({0, 0, 4, 4}, v).ok();
  ok &= Write(dir, "four_by_four", four);

  // Growth in every direction, pruned uniform observed block, coarse full bits.
  tessera::WaveletMap spread;
  ok &= spread.addDelta(-300, 17, -2.0f).ok();
  ok &= spread.addDelta(250, -90, 3.0f).ok();
  std::vector<float> block(32 * 32, -7.0f);
  ok &= spread.addPatch({-64, -64, -32, -32}, block.data()).ok();
  ok &= spread.addDelta(-40, -40, 0.5f).ok();
  ok &= Write(dir, "spread", spread);

  // A small scan rasterized into a map (mixed shapes as real maps have them).
  tessera::PolarModel model({-1.2, 0.1, 25, 0.1}, {0.0, 0.1, 20});
  for (int b = 0; b < 25; ++b) {
    const int z = 5 + (b * 7) % 14;
    for (int i = 0; i < z - 1; ++i) model.at(b, i) = -2.0f;
    model.at(b, z - 1) = 3.0f;
  }
  tessera::WaveletMap scan(tessera::WaveletMapOptions{0.1});
  ok &= scan.rasterize(model, {0.03, -0.02, 0.4}, {}).ok();
  ok &= scan.rasterize(model, {0.13, 0.05, 0.6}, {}).ok();
  ok &= Write(dir, "scan", scan);
  if (!ok) {
    std::fprintf(stderr, "could not write the corpus\n");
    return 1;
  }
  return 0;
}
