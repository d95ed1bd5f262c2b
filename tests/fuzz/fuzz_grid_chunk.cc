// libFuzzer target for tessera/grid chunks as the gateway takes them off the wire:
// CDR deserialisation of msg::GridChunk (idl/Grid.idl), DecodeGridChunk's validation
// (dds/GridCodec.h, with the gateway's defaults), then WorldMap::seedChunk of what it
// accepts (gateway/MapFeed.cc).
// Beyond "no crash, no sanitizer report" it checks the decoder's promises: a refusal
// has a message; an accepted chunk has the sample's key, revision and cell size,
// 64 x 64 values that are NaN or within the bound, a position within
// kMaxGridChunkDistanceM, and re-encodes to a chunk that decodes the same; the map
// seeded with it reads back its values, clamped to the map's bound.
//
// Seeds in tests/fuzz/corpus/grid_chunk (written by make_grid_chunk_corpus.cc).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "GridPubSubTypes.h"
#include "dds/GridCodec.h"
#include "gateway/WorldMap.h"
#include "tests/fuzz/FuzzCdr.h"

namespace {

constexpr double kCellM = 0.05;            // WorldMapOptions' and fusion's default
constexpr float kMaxAbsLogOdds = 100.0f;   // MapFeedOptions' default

void Require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tessera::msg::GridChunk in;
  if (!tessera::fuzz::FromCdr<tessera::msg::GridChunkPubSubType>(data, size, in)) return 0;
  const auto chunk = tessera::DecodeGridChunk(in, kCellM, kMaxAbsLogOdds);
  if (!chunk) {
    Require(!chunk.error().message.empty());
    return 0;
  }
  constexpr size_t kCells = static_cast<size_t>(tessera::WorldGrid::kChunkCells) * tessera::WorldGrid::kChunkCells;
  Require(chunk->key.cx == in.cx() && chunk->key.cy == in.cy() && chunk->revision == in.revision());
  Require(chunk->cell_m == in.cell_m() && std::abs(chunk->cell_m - kCellM) <= 1e-9 * kCellM);
  Require(chunk->values == &in.log_odds() && chunk->values->size() == kCells);
  const double chunk_m = tessera::WorldGrid::kChunkCells * kCellM;
  Require(std::abs(static_cast<double>(chunk->key.cx)) * chunk_m <= tessera::kMaxGridChunkDistanceM &&
          std::abs(static_cast<double>(chunk->key.cy)) * chunk_m <= tessera::kMaxGridChunkDistanceM);
  for (float v : *chunk->values) Require(std::isnan(v) || std::abs(v) <= kMaxAbsLogOdds);

  tessera::WorldGrid::Chunk values(chunk->values->begin(), chunk->values->end());
  tessera::msg::GridChunk again;
  tessera::EncodeGridChunk(chunk->key, values, chunk->cell_m, chunk->revision, in.stamp_ns(), again);
  const auto chunk2 = tessera::DecodeGridChunk(again, kCellM, kMaxAbsLogOdds);
  Require(chunk2.ok() && chunk2->key.cx == chunk->key.cx && chunk2->key.cy == chunk->key.cy &&
          chunk2->revision == chunk->revision);
  for (size_t i = 0; i < kCells; ++i) {
    const float a = (*chunk->values)[i], b = (*chunk2->values)[i];
    Require((std::isnan(a) && std::isnan(b)) || a == b);
  }

  tessera::WorldMapOptions map_options;
  map_options.cell_m = kCellM;
  tessera::WorldMap map(map_options, tessera::SeedMode::kFromGrid);
  // Chunks beyond the map's own index bound are ignored (counted), not seeded.
  if (!map.seedChunk(chunk->key, chunk->revision, chunk->values->data())) return 0;
  tessera::ChunkDelta where;
  where.key = chunk->key;
  std::vector<float> back(kCells);
  Require(map.readLevel(0, where.cells(), back.data()).ok());
  for (size_t i = 0; i < kCells; ++i) {
    const float v = (*chunk->values)[i];
    if (std::isnan(v)) {
      Require(std::isnan(back[i]));
      continue;
    }
    // The wavelet store sums in float: equal within its rounding, not bit for bit.
    const float want = std::clamp(v, -map_options.clamp_log_odds, map_options.clamp_log_odds);
    Require(std::abs(back[i] - want) <= 1e-3f);
  }
  return 0;
}
