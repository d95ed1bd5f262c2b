#pragma once
// WorldGrid chunks <-> tessera::msg::GridChunk (idl/Grid.idl), with validation.
#include "Grid.h"
#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

void EncodeGridChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision, int64_t stamp_ns,
                     msg::GridChunk& out);

struct DecodedChunk {
  ChunkKey key;
  double cell_m = 0.0;
  uint64_t revision = 0;
  const std::vector<float>* values = nullptr;  // points into the message
};
// Checks chunk size, value count, cell size (must equal expected_cell_m) and values
// (finite or NaN for unknown; |L| <= max_abs_log_odds).
Expected<DecodedChunk> DecodeGridChunk(const msg::GridChunk& in, double expected_cell_m, float max_abs_log_odds);

}  // namespace tessera
