// libFuzzer target for the gateway's persisted map file (gateway/MapStore.h: the
// "TWMF" header, sessions, the WaveletMap payload, the CRC) and what the gateway does
// with an accepted one (WorldMap::restore, then reads, an update and a re-save).
// Beyond "no crash, no sanitizer report": a refused file has a message, an accepted
// one restores or is refused with a message, and a restored map answers reads and
// saves to a file that loads again.
//
// Built with -DTESSERA_FUZZ=ON (tests/fuzz/CMakeLists.txt); seeds in
// tests/fuzz/corpus/map_file (from make_map_file_corpus.cc):
//   build-fuzz/tests/fuzz/fuzz_map_file -max_total_time=60 tests/fuzz/corpus/map_file
// The CRC is checked first, so mutated inputs mostly stop there; -use_value_profile=1
// or the corpus' valid files (whose CRC libFuzzer's CMP tracing learns) get deeper.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "gateway/MapStore.h"

namespace {
void Require(bool condition) {
  if (!condition) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tessera;
  auto c = DecodeMapFile(std::span<const uint8_t>(data, size));
  if (!c.ok()) {
    Require(!c.error().message.empty());
    return 0;
  }
  WorldMapOptions o;
  o.cell_m = c->map.cellSize();
  if (!o.validate().ok()) return 0;
  WorldMap m(o);
  const auto sessions = c->sessions;
  if (auto st = m.restore(std::move(c->map), sessions, c->bounds, c->chunk_revisions); !st.ok()) {
    Require(!st.error().message.empty());
    return 0;
  }
  const CellBounds b = m.bounds();
  if (!b.empty()) {
    float v[4];
    const CellBounds corner{b.min_x, b.min_y, b.min_x + 2, b.min_y + 2};
    Require(m.readLevel(0, corner, v).ok());
    for (float x : v) Require(std::isnan(x) || std::isfinite(x));
    float coarse;
    Require(m.readLevel(40, {-1, -1, 0, 0}, &coarse).ok());
  }
  (void)m.status();
  // An update on the restored map, then a save that loads again.
  MapUpdate u;
  u.session_id = 1;
  u.sequence = 1;
  u.cell_m = o.cell_m;
  ChunkDelta d;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  d.delta[0] = 1.0f;
  u.chunks.push_back(d);
  Require(m.apply(u).ok());
  const std::vector<uint8_t> again = EncodeMapFile(m.snapshot(), 0);
  Require(DecodeMapFile(again).ok());
  return 0;
}
