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
// Chunks whose near corner lies farther than this from the world origin, along x or
// y, are refused: one chunk that far would stretch the map's bounds (and its tile
// pyramid). Fusion accepts poses up to 1e7 m from the origin (kMaxWorldCoordinateM,
// fusion/GridFuser.h) and a model reaches at most 65535 cells of 10 m beyond, so no
// chunk it writes is farther; twice that leaves room and keeps indices within int32
// down to 1 mm cells.
inline constexpr double kMaxGridChunkDistanceM = 2e7;

// Checks chunk size, value count, chunk position (kMaxGridChunkDistanceM),
// cell size (must equal expected_cell_m), stamp (>= 0) and values (finite or NaN
// for unknown; |L| <= max_abs_log_odds). Stateless: revisions and stamps are
// compared with earlier chunks by the gateway.
Expected<DecodedChunk> DecodeGridChunk(const msg::GridChunk& in, double expected_cell_m, float max_abs_log_odds);

}  // namespace tessera
