// Writes the seed files of tests/fuzz/corpus/grid_chunk/ (CDR-serialized
// msg::GridChunk samples as fusion publishes them on tessera/grid: a sparse chunk with
// unknown cells, a dense one at the clamp, one far from the origin). Not part of the
// build; link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen -I/usr/include/eigen3 tests/fuzz/make_grid_chunk_corpus.cc \
//     build/dds/libtessera_dds.a build/idl/libtessera_idl.a build/core/libtessera_core.a \
//     -lfastrtps -lfastcdr -o /tmp/make_grid_chunk_corpus
//   /tmp/make_grid_chunk_corpus tests/fuzz/corpus/grid_chunk
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "GridPubSubTypes.h"
#include "dds/GridCodec.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

bool Write(const std::string& path, tessera::ChunkKey key, const tessera::WorldGrid::Chunk& values, uint64_t revision) {
  tessera::msg::GridChunk m;
  tessera::EncodeGridChunk(key, values, 0.05, revision, 1'700'000'000'000'000'000, m);
  return tessera::fuzz::WriteCdr<tessera::msg::GridChunkPubSubType>(path, m);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  constexpr int kCells = tessera::WorldGrid::kChunkCells * tessera::WorldGrid::kChunkCells;
  tessera::WorldGrid::Chunk sparse(kCells, std::numeric_limits<float>::quiet_NaN());
  for (int i = 0; i < kCells; i += 7) sparse[static_cast<size_t>(i)] = (i % 3 == 0) ? -2.2f : 0.85f;
  bool ok = Write(dir + "/sparse", {0, 0}, sparse, 1);
  tessera::WorldGrid::Chunk dense(kCells);
  for (int i = 0; i < kCells; ++i) dense[static_cast<size_t>(i)] = (i % 2 == 0) ? 7.0f : -7.0f;
  ok &= Write(dir + "/dense_clamped", {-3, 12}, dense, 42);
  tessera::WorldGrid::Chunk unknown(kCells, std::numeric_limits<float>::quiet_NaN());
  ok &= Write(dir + "/all_unknown", {5, -5}, unknown, 2);
  ok &= Write(dir + "/far", {-6'000'000, 6'000'000}, sparse, 7);
  return ok ? 0 : 1;
}
