#pragma once
// A sparse, world-aligned log-odds grid that grows with what was observed.
// World cell (ix, iy) covers [ix*cell_m, (ix+1)*cell_m) x [iy*cell_m, (iy+1)*cell_m)
// (x east, y north, metres). Storage is in square chunks of kChunkCells cells that
// exist only where something was observed. Unknown cells hold NaN: "never observed"
// is distinct from "observed, p = 0.5".
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <unordered_map>
#include <vector>

#include "core/CellBounds.h"

namespace tessera {

struct ChunkKey {
  int32_t cx = 0;
  int32_t cy = 0;
  bool operator==(const ChunkKey& o) const { return cx == o.cx && cy == o.cy; }
  bool operator<(const ChunkKey& o) const { return cy != o.cy ? cy < o.cy : cx < o.cx; }
};

struct ChunkKeyHash {
  size_t operator()(const ChunkKey& k) const {
    return std::hash<uint64_t>()((static_cast<uint64_t>(static_cast<uint32_t>(k.cx)) << 32) |
                                 static_cast<uint32_t>(k.cy));
  }
};

// Cells [x0, x1) of world row iy, whose values start at values[offset] of an array
// the run belongs to (a sparse update: fusion/WarpBackend.h's SparsePatch).
struct CellRun {
  int64_t iy = 0, x0 = 0, x1 = 0;
  size_t offset = 0;
};

class WorldGrid {
 public:
  static constexpr int kChunkCells = 64;
  static constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();
  using Chunk = std::vector<float>;  // kChunkCells^2, row-major, row = y

  explicit WorldGrid(double cell_m);

  double cellSize() const { return cell_m_; }
  int64_t cellIndexOf(double coord_m) const { return static_cast<int64_t>(std::floor(coord_m / cell_m_)); }
  static ChunkKey ChunkOf(int64_t ix, int64_t iy);
  // The cells of a chunk.
  static CellBounds BoundsOf(ChunkKey k) {
    const int64_t x = int64_t{k.cx} * kChunkCells, y = int64_t{k.cy} * kChunkCells;
    return {x, y, x + kChunkCells, y + kChunkCells};
  }

  // NaN when never observed.
  float get(int64_t ix, int64_t iy) const;
  // Adds a log-odds delta and clamps to [-clamp, clamp]; an unknown cell starts at 0.
  // A zero delta leaves the cell as it was (it carries no information).
  void add(int64_t ix, int64_t iy, float delta, float clamp);
  // The same as add() for every cell of the runs (sorted by row, then x, not
  // overlapping; cell ix of run r has delta values[r.offset + ix - r.x0]), but with one
  // chunk lookup per chunk and 64-row band instead of one per cell, and a branch-free
  // inner loop. Returns the number of non-zero deltas (cells changed).
  uint64_t addRuns(const CellRun* runs, size_t run_count, const float* values, float clamp);
  // Replaces a whole chunk (kChunkCells^2 values, NaN for unknown).
  void setChunk(ChunkKey key, const float* values);

  const Chunk* findChunk(ChunkKey key) const;
  Chunk& chunk(ChunkKey key);  // created (all unknown) on first use
  size_t chunkCount() const { return chunks_.size(); }
  template <class F>
  void forEachChunk(F&& f) const {
    for (const auto& [k, c] : chunks_) f(k, c);
  }

  // Chunks changed since the last call, in a stable order.
  std::vector<ChunkKey> takeDirty();
  void markDirty(ChunkKey key) { dirty_.emplace(key, true); }
  // Bounds of all existing chunks, in cells; empty when the grid is empty.
  CellBounds bounds() const;

 private:
  double cell_m_;
  std::unordered_map<ChunkKey, Chunk, ChunkKeyHash> chunks_;
  std::unordered_map<ChunkKey, bool, ChunkKeyHash> dirty_;
};

}  // namespace tessera
