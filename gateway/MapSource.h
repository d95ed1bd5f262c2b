#pragma once
// What the HTTP server reads the map through, so it depends on no particular map
// owner (the gateway's wavelet world map, a WorldGrid in tests, a loaded file).
//
// Multi-scale reads. Level l is the map seen in blocks of 2^l x 2^l world cells:
// block (jx, jy) of level l covers cells [jx 2^l, (jx+1) 2^l) x [jy 2^l, (jy+1) 2^l)
// (world-aligned, as the wavelet tree's scaling coefficients are). Its value is the
// block's OBSERVED cells reduced to one (BlockReduction), NaN when none is observed. A tile
// pyramid whose origin is a multiple of 2^Z cells (TilePyramid::FitAligned) reads
// every tile of every zoom as one readLevel call of 256 x 256 blocks.
//
// Changes. Every applied update increments version() and records the cells it
// touched; changesSince(v) tells a poller (the tile cache, the WebSocket push) what
// changed after version v. The log is bounded: when v is older than what is kept,
// the answer says `everything`.
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/Expected.h"
#include "core/WorldGrid.h"  // CellBounds

namespace tessera {

// How a block of a coarse level becomes one value.
enum class BlockReduction {
  kMean,  // the mean log-odds over its observed cells: the wavelet tree's own scaling coefficient
  // Walls first: the largest log-odds over its observed cells when that reaches
  // kWallLogOdds (an occupied cell, by map_server's occupied_thresh), else the mean. A
  // wall one cell thick stays a wall at every level; a free block stays free.
  kMax,
};
// log(0.65 / 0.35): map_server's occupied_thresh p = 0.65 (MapExport.h) as log-odds.
inline constexpr float kWallLogOdds = 0.6190392f;

struct MapChanges {
  uint64_t version = 0;             // the source's version() when answered
  bool everything = false;          // the log no longer reaches back to the asked version
  std::vector<CellBounds> regions;  // cells changed after the asked version (may overlap)
};

class MapSource {
 public:
  virtual ~MapSource() = default;

  virtual double cellSize() const = 0;  // metres per world cell
  // Cells that hold anything observed (bounding box); empty when the map is empty.
  virtual CellBounds bounds() const = 0;
  // Writes blocks.width * blocks.height values, row-major, row 0 = blocks.min_y
  // (SOUTH: world y grows north), as defined above. `blocks` is in block indices of
  // `level`. kInvalidArgument for a level outside [0, 40] or an empty region.
  // Thread-safe: called concurrently from the server's workers. (At level 0 every
  // reduction is the cell itself.)
  virtual Status readLevel(int level, const CellBounds& blocks, BlockReduction reduction, float* out) const = 0;
  // The means (BlockReduction::kMean).
  Status readLevel(int level, const CellBounds& blocks, float* out) const {
    return readLevel(level, blocks, BlockReduction::kMean, out);
  }
  virtual uint64_t version() const = 0;
  virtual MapChanges changesSince(uint64_t version) const = 0;
  // Extra status fields (sensors seen, samples fused, ...), merged into /api/status:
  // a JSON object whose top-level keys join the gateway's. Must be thread-safe.
  virtual nlohmann::json status() const = 0;
};

}  // namespace tessera
