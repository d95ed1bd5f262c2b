#pragma once
// Fusion split by region: several fusion processes each own a fixed part of the
// world grid's chunks, so that together they fuse every cell once and no cell is
// owned by two of them. Pure (core/ only): the fuser clips its writes with it, and
// the transport's filter and the benchmark can ask which shards a model touches.
//
// The unit of ownership is a super-tile, a square of super_tile_chunks x
// super_tile_chunks chunks (core/WorldGrid.h: 64 x 64 cells each). Super-tile
// (sx, sy) holds chunk (cx, cy) when sx = floor(cx / S), sy = floor(cy / S), and it
// belongs to shard ShardOfSuperTile(sx, sy, count):
//
//   key = (uint64(uint32(sx)) << 32) | uint64(uint32(sy))   (two's complement: -1 is 0xffffffff)
//   z   = key + 0x9E3779B97F4A7C15
//   z   = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9
//   z   = (z ^ (z >> 27)) * 0x94D049BB133111EB
//   z   =  z ^ (z >> 31)
//   shard = z mod count
//
// (SplitMix64's finaliser over the key, all arithmetic modulo 2^64.) A fixed hash,
// not a table: every process, and any other implementation, computes the same
// assignment from (N, S) alone. A hash rather than stripes or a checkerboard: the
// shares are even whatever N (tests/fusion/ShardPartitionTest.cc holds each within
// 3 % of 1/N over 256 x 256 super-tiles), and no shard owns a whole street the
// vehicle drives along.
//
// The super-tile's size trades spread for overlap: a model whose footprint spans k
// super-tiles touches up to k shards (each warps it and keeps its own cells), so
// larger tiles make fewer models straddle shards, smaller ones spread a dense area
// over more of them.
#include <bitset>
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/CellBounds.h"
#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

// The most shards a partition has (the size of a ShardSet).
inline constexpr int kMaxShards = 256;
// Shards by index: bit i set when shard i is in the set.
using ShardSet = std::bitset<kMaxShards>;

struct ShardPartitionOptions {
  int shard_index = 0;        // this process's shard, in [0, shard_count)
  int shard_count = 1;        // shards the world is split into; 1: one shard owns everything (unsharded)
  int super_tile_chunks = 8;  // side of a super-tile (chunks): 512 cells, 25.6 m at 5 cm cells
  Status validate() const;
};

// "I/N" as `tessera fusion --shard` takes it: shard I of N, the default super-tile.
// Refuses anything else (signs, spaces, I >= N, N outside [1, kMaxShards]).
Expected<ShardPartitionOptions> ParseShardPartition(std::string_view text);

// The assignment documented above, for any shard count in [1, kMaxShards].
uint64_t SuperTileHash(int32_t sx, int32_t sy);
int ShardOfSuperTile(int32_t sx, int32_t sy, int shard_count);

class ShardPartition {
 public:
  // The options must be valid (validate()).
  explicit ShardPartition(ShardPartitionOptions options);

  const ShardPartitionOptions& options() const { return o_; }
  int shardOfChunk(ChunkKey key) const;
  bool ownsChunk(ChunkKey key) const { return shardOfChunk(key) == o_.shard_index; }
  bool ownsCell(int64_t ix, int64_t iy) const { return ownsChunk(WorldGrid::ChunkOf(ix, iy)); }
  // The shards owning a chunk that holds a cell of `cells` (empty bounds: none).
  // For a model, its footprint (fusion/ModelFootprint.h): the shards that would
  // write some of it. Stops looking once every shard is in the set.
  ShardSet shardsTouching(const CellBounds& cells) const;
  // Whether this shard owns a chunk holding a cell of `cells`; stops at the first.
  bool touches(const CellBounds& cells) const;
  // Writes to `out` (cleared first) the rows of `cells` that lie in rows of super-tiles
  // holding a chunk this shard owns, one band per such row of super-tiles (bottom to
  // top), each from cells.min_x to the end of the row's last owned super-tile. A band
  // starts where `cells` does, not at its first owned super-tile, so that a warp whose
  // cells are computed from the left edge of its window (fusion/cpu/RowFrame.h) gives
  // every cell of a band the value it has in a warp of all of `cells`; cells in other
  // shards' super-tiles inside a band are still for clipRuns() to drop.
  void ownedBands(const CellBounds& cells, std::vector<CellBounds>& out) const;
  // Writes to `out` (cleared first) the cells of `runs` (sorted by row, then x, as a
  // SparsePatch holds them) that lie in chunks this shard owns, in the same order:
  // each run is cut at super-tile edges and the pieces in other shards' super-tiles
  // dropped; a piece's offset still points at its own first value, so the values
  // need no copy. Work per run and super-tile edge crossed, none per cell. `out` is
  // the caller's, kept for its memory.
  void clipRuns(const std::vector<CellRun>& runs, std::vector<CellRun>& out) const;

 private:
  // The super-tile range (inclusive) holding `cells`, which must not be empty.
  struct TileRange {
    int64_t sx0, sy0, sx1, sy1;
  };
  TileRange tilesOf(const CellBounds& cells) const;
  bool ownsTile(int64_t sx, int64_t sy) const {
    return ShardOfSuperTile(static_cast<int32_t>(sx), static_cast<int32_t>(sy), o_.shard_count) == o_.shard_index;
  }

  ShardPartitionOptions o_;
  int64_t tile_cells_;  // side of a super-tile in cells
};

}  // namespace tessera
