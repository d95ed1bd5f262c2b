// Writes the seed files of tests/fuzz/corpus/map_update/ (CDR-serialized
// msg::MapUpdate samples: one chunk, several chunks with observed runs). Not part of
// the build; link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen -I/usr/include/eigen3 tests/fuzz/make_map_update_corpus.cc \
//     build/dds/libtessera_dds.a build/idl/libtessera_idl.a build/core/libtessera_core.a \
//     -lfastrtps -lfastcdr -o /tmp/make_map_update_corpus
//   /tmp/make_map_update_corpus tests/fuzz/corpus/map_update
#include <cstdio>
#include <fstream>
#include <string>

#include "MapUpdatePubSubTypes.h"
#include "dds/MapUpdateCodec.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {
bool Write(const std::string& path, const tessera::MapUpdate& u) {
  tessera::msg::MapUpdate m;
  tessera::EncodeMapUpdate(u, m);
  return tessera::fuzz::WriteCdr<tessera::msg::MapUpdatePubSubType>(path, m);
}
tessera::ChunkDelta Chunk(int cx, int cy, uint64_t rev, int stride, float v) {
  tessera::ChunkDelta d;
  d.key = {cx, cy};
  d.revision = rev;
  d.previous_revision = rev > 1 ? rev - 1 : 0;
  d.delta.assign(tessera::ChunkDelta::kCells, 0.0f);
  for (int i = 0; i < tessera::ChunkDelta::kCells; i += stride) d.delta[static_cast<size_t>(i)] = v;
  return d;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  tessera::MapUpdate u;
  u.session_id = 0x1234;
  u.sequence = 1;
  u.cell_m = 0.05;
  u.chunks.push_back(Chunk(0, 0, 1, 3, 0.85f));
  bool ok = Write(dir + "/one_chunk", u);
  u.sequence = 2;
  u.chunks.push_back(Chunk(-1, 2, 2, 17, -3.4f));
  u.chunks.push_back(Chunk(5, -7, 3, 1, 7.0f));
  u.chunks[1].newly_observed[10] = 0xFFFF0000FFFF0000ull;
  ok &= Write(dir + "/three_chunks", u);
  u.chunks.clear();
  ok &= Write(dir + "/no_chunks", u);
  return ok ? 0 : 1;
}
