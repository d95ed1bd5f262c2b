#include "dds/GridCodec.h"

#include <cmath>

namespace tessera {

void EncodeGridChunk(ChunkKey key, const WorldGrid::Chunk& chunk, double cell_m, uint64_t revision, int64_t stamp_ns,
                     msg::GridChunk& out) {
  out.cx(key.cx);
  out.cy(key.cy);
  out.cell_m(cell_m);
  out.chunk_cells(static_cast<uint16_t>(WorldGrid::kChunkCells));
  out.revision(revision);
  out.stamp_ns(stamp_ns);
  out.log_odds() = chunk;
}

Expected<DecodedChunk> DecodeGridChunk(const msg::GridChunk& in, double expected_cell_m, float max_abs_log_odds) {
  auto bad = [](ErrorKind k, const std::string& m) { return MakeError(k, "grid chunk: " + m); };
  if (in.chunk_cells() != WorldGrid::kChunkCells)
    return bad(ErrorKind::kInconsistent, "chunk_cells " + std::to_string(in.chunk_cells()) + ", expected " +
                                             std::to_string(WorldGrid::kChunkCells));
  const size_t n = static_cast<size_t>(WorldGrid::kChunkCells) * WorldGrid::kChunkCells;
  if (in.log_odds().size() != n)
    return bad(ErrorKind::kInconsistent, std::to_string(in.log_odds().size()) + " values, expected " + std::to_string(n));
  const double chunk_m = WorldGrid::kChunkCells * expected_cell_m;
  if (std::abs(static_cast<double>(in.cx())) * chunk_m > kMaxGridChunkDistanceM ||
      std::abs(static_cast<double>(in.cy())) * chunk_m > kMaxGridChunkDistanceM)
    return bad(ErrorKind::kOutOfRange, "chunk (" + std::to_string(in.cx()) + ", " + std::to_string(in.cy()) +
                                           ") lies more than 2e7 m from the world origin");
  if (in.stamp_ns() < 0) return bad(ErrorKind::kOutOfRange, "negative stamp_ns " + std::to_string(in.stamp_ns()));
  if (!(std::abs(in.cell_m() - expected_cell_m) <= 1e-9 * expected_cell_m))
    return bad(ErrorKind::kInconsistent, "cell_m " + std::to_string(in.cell_m()) + " differs from the map's " +
                                             std::to_string(expected_cell_m));
  for (float v : in.log_odds())
    if (!std::isnan(v) && !(std::abs(v) <= max_abs_log_odds))
      return bad(ErrorKind::kOutOfRange, "log-odds value " + std::to_string(v) + " outside ±" +
                                             std::to_string(max_abs_log_odds));
  return DecodedChunk{{in.cx(), in.cy()}, in.cell_m(), in.revision(), &in.log_odds()};
}

}  // namespace tessera
