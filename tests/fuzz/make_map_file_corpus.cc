// Writes the seed files of tests/fuzz/corpus/map_file/ (small valid map files: empty,
// one chunk from one session, two sessions over a larger area, a map saved while
// seeding with its chunk revisions; one_chunk_v1 is a format version 1 file kept from
// before the revisions, not written here). Not part of the build:
//   g++ -std=c++20 -I. -I/usr/include/eigen3 tests/fuzz/make_map_file_corpus.cc gateway/MapStore.cc \
//     gateway/WorldMap.cc wavelet/*.cc core/Expected.cc core/PolarModel.cc core/WorldGrid.cc \
//     -lz -o /tmp/make_map_file_corpus
//   /tmp/make_map_file_corpus tests/fuzz/corpus/map_file
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "gateway/MapStore.h"

namespace {
bool Write(const std::string& dir, const char* name, const tessera::WorldMap& m) {
  const std::vector<uint8_t> b = tessera::EncodeMapFile(m.snapshot(), 1700000000000000000);
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  return static_cast<bool>(out);
}
tessera::MapUpdate Update(uint64_t session, uint64_t seq, int cx, int cy, float v) {
  tessera::MapUpdate u;
  u.session_id = session;
  u.sequence = seq;
  u.cell_m = 0.05;
  tessera::ChunkDelta d;
  d.key = {cx, cy};
  d.revision = seq;
  d.delta.assign(tessera::ChunkDelta::kCells, 0.0f);
  for (int i = 0; i < tessera::ChunkDelta::kCells; i += 5) d.delta[static_cast<size_t>(i)] = v;
  d.newly_observed[3] = 0xFFull;  // a few observed zeros
  u.chunks.push_back(d);
  return u;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  bool ok = true;
  tessera::WorldMap empty(tessera::WorldMapOptions{});
  ok &= Write(dir, "empty", empty);
  tessera::WorldMap one(tessera::WorldMapOptions{});
  ok &= one.apply(Update(7, 1, 0, 0, 1.5f)).ok();
  ok &= Write(dir, "one_chunk", one);
  tessera::WorldMap two(tessera::WorldMapOptions{});
  ok &= two.apply(Update(7, 1, -3, 2, -2.0f)).ok();
  ok &= two.apply(Update(7, 2, 5, -1, 7.0f)).ok();
  ok &= two.apply(Update(9, 1, -3, 2, 3.0f)).ok();
  ok &= Write(dir, "two_sessions", two);
  tessera::WorldMap seeding(tessera::WorldMapOptions{}, tessera::SeedMode::kFromGrid);
  std::vector<float> values(tessera::ChunkDelta::kCells, 0.75f);
  ok &= seeding.seedChunk({4, -2}, 12, values.data());
  ok &= seeding.apply(Update(7, 1, 1, 1, -1.0f)).ok();
  ok &= Write(dir, "seeding", seeding);
  return ok ? 0 : 1;
}
