#pragma once
// The largest log-odds over the observed cells of every block of the coarse levels, for
// tiles that keep thin walls at every zoom (MapSource's BlockReduction::kMax).
//
// The world map is a Haar wavelet tree: its scaling coefficients are block means, and a
// wall one cell thick in a block of 32 x 32 free cells all but vanishes in the mean.
// A maximum is not linear, so no coefficient holds it: this pyramid keeps it beside the
// tree, fed a chunk at a time with the chunk's cells after every update (a maximum can
// fall when a cell is cleared, so each update recomputes it from the cells, not from
// the delta).
//
// Layout. Levels 2..6 inside each 64 x 64 chunk (a level-6 block is one chunk), dense,
// per chunk: 16^2 + 8^2 + 4^2 + 2^2 + 1 floats (1.4 KB). Levels 7..kTopLevel in a sparse
// map per level, each block the maximum of its four children. Levels 0 and 1 are the
// cells' own business (the caller reads them from the tree: a 2 x 2 maximum costs no
// more than the cells). NaN: no observed cell in the block.
#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera {

class BlockMaxPyramid {
 public:
  static constexpr int kChunkCells = WorldGrid::kChunkCells;  // 64
  static constexpr int kFirstLevel = 2;                        // the lowest level kept
  static constexpr int kChunkLevel = 6;                        // a chunk is one block of it
  static constexpr int kTopLevel = 40;                         // MapSource's highest level

  // Replaces chunk `key`'s cells (kChunkCells^2 values, row-major, row 0 = its southmost
  // row, NaN = never observed) and the maxima of every block above them.
  void setChunk(ChunkKey key, const float* cells);
  // Writes the maxima of `blocks` (block indices of `level`, kFirstLevel..kTopLevel),
  // row-major, row 0 = blocks.min_y; NaN where no cell is observed. kInvalidArgument
  // for another level or an empty region.
  Status read(int level, const CellBounds& blocks, float* out) const;
  void clear();
  size_t chunkCount() const { return chunks_.size(); }

 private:
  // Levels 2..6 of one chunk: offsets of each level's rows in `v`.
  static constexpr int LevelSide(int level) { return kChunkCells >> level; }
  static constexpr std::array<int, kChunkLevel + 1> kOffset = {0, 0, 0, 256, 320, 336, 340};
  static constexpr int kChunkFloats = 341;
  struct Chunk {
    std::array<float, kChunkFloats> v;
  };
  float chunkBlock(const Chunk& c, int level, int x, int y) const {
    return c.v[static_cast<size_t>(kOffset[level] + y * LevelSide(level) + x)];
  }
  float block(int level, int64_t bx, int64_t by) const;  // level >= kChunkLevel
  static uint64_t Key(int64_t bx, int64_t by) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(bx)) << 32) | static_cast<uint32_t>(by);
  }

  std::unordered_map<ChunkKey, Chunk, ChunkKeyHash> chunks_;
  // Levels 7..kTopLevel, index level - 7.
  std::array<std::unordered_map<uint64_t, float>, kTopLevel - kChunkLevel> upper_;
};

}  // namespace tessera
