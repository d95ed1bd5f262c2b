// libFuzzer target for WaveletMap::Deserialize (wavelet/WaveletMapCodec.h). Beyond "no crash,
// no sanitizer report", it checks the loader's promises: an accepted file is canonical
// (serialize() gives back exactly the same bytes), and the loaded map answers reads and
// takes updates.
//
// Build and run (clang, outside CMake; seeds from make_wavelet_map_corpus.cc):
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -I. -I/usr/include/eigen3 \
//     tests/fuzz/fuzz_wavelet_map.cc wavelet/*.cc core/Expected.cc core/PolarModel.cc \
//     core/WorldGrid.cc -lz -o /tmp/fuzz_wavelet_map
//   /tmp/fuzz_wavelet_map -max_total_time=20 /tmp/wavelet_corpus tests/fuzz/corpus/wavelet_map
// The checksum is verified after the structure, so inputs with a wrong CRC still
// exercise the whole parser before they are refused.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "wavelet/WaveletMap.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto map = tessera::WaveletMap::Deserialize(std::span<const uint8_t>(data, size));
  if (!map.ok()) {
    Require(!map.error().message.empty());
    return 0;
  }
  tessera::WaveletMap& m = map.value();
  const std::vector<uint8_t> again = m.serialize();
  Require(again.size() == size && std::equal(again.begin(), again.end(), data));
  Require(m.nodeCount() >= 1);
  Require(m.observedCount() >= 0);
  const tessera::CellBounds r = m.rootBounds();
  // A few reads across the root (values stay finite: coefficients are bounded on load).
  for (int k = 0; k < 16; ++k) {
    const int64_t x = r.min_x + (r.max_x - r.min_x) * k / 16, y = r.min_y + (r.max_y - r.min_y) * (15 - k) / 16;
    Require(std::isfinite(m.cell(x, y)));
    (void)m.observed(x, y);
  }
  float coarse[4], fraction[4];
  Require(m.readLevel(m.rootLevel() - 1, {-1, -1, 1, 1}, coarse, fraction).ok());
  for (float f : fraction) Require(f >= 0.0f && f <= 1.0f);
  // Updates and maintenance on a loaded map.
  Require(m.addDelta(0, 0, 1.0f).ok());
  Require(m.observed(0, 0));
  (void)m.prune();
  Require(m.compress(1e-3f).ok());
  m.compact();
  Require(tessera::WaveletMap::Deserialize(m.serialize()).ok());
  return 0;
}
