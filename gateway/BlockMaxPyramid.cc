#include "gateway/BlockMaxPyramid.h"

#include <cmath>
#include <limits>
#include <string>

namespace tessera {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The larger of two, NaN (no observed cell) losing to any number.
float Max(float a, float b) { return std::fmax(a, b); }

}  // namespace

void BlockMaxPyramid::setChunk(ChunkKey key, const float* cells) {
  Chunk c;
  // Level 2: 4 x 4 cells a block.
  constexpr int s2 = LevelSide(kFirstLevel);
  for (int by = 0; by < s2; ++by)
    for (int bx = 0; bx < s2; ++bx) {
      float m = kNaN;
      for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) m = Max(m, cells[(by * 4 + y) * kChunkCells + bx * 4 + x]);
      c.v[static_cast<size_t>(kOffset[kFirstLevel] + by * s2 + bx)] = m;
    }
  for (int level = kFirstLevel + 1; level <= kChunkLevel; ++level) {
    const int side = LevelSide(level);
    for (int by = 0; by < side; ++by)
      for (int bx = 0; bx < side; ++bx) {
        const float m = Max(Max(chunkBlock(c, level - 1, 2 * bx, 2 * by), chunkBlock(c, level - 1, 2 * bx + 1, 2 * by)),
                            Max(chunkBlock(c, level - 1, 2 * bx, 2 * by + 1),
                                chunkBlock(c, level - 1, 2 * bx + 1, 2 * by + 1)));
        c.v[static_cast<size_t>(kOffset[level] + by * side + bx)] = m;
      }
  }
  chunks_[key] = c;
  // Up the levels above the chunk: each parent from its four children.
  int64_t bx = key.cx, by = key.cy;
  for (int level = kChunkLevel + 1; level <= kTopLevel; ++level) {
    bx = bx >> 1, by = by >> 1;  // floor: arithmetic shift of a negative index
    const float m = Max(Max(block(level - 1, 2 * bx, 2 * by), block(level - 1, 2 * bx + 1, 2 * by)),
                        Max(block(level - 1, 2 * bx, 2 * by + 1), block(level - 1, 2 * bx + 1, 2 * by + 1)));
    auto& map = upper_[static_cast<size_t>(level - kChunkLevel - 1)];
    if (std::isnan(m)) {
      map.erase(Key(bx, by));
    } else {
      map[Key(bx, by)] = m;
    }
  }
}

float BlockMaxPyramid::block(int level, int64_t bx, int64_t by) const {
  if (level == kChunkLevel) {
    auto it = chunks_.find({static_cast<int32_t>(bx), static_cast<int32_t>(by)});
    return it == chunks_.end() ? kNaN : it->second.v[kChunkFloats - 1];
  }
  const auto& map = upper_[static_cast<size_t>(level - kChunkLevel - 1)];
  auto it = map.find(Key(bx, by));
  return it == map.end() ? kNaN : it->second;
}

Status BlockMaxPyramid::read(int level, const CellBounds& blocks, float* out) const {
  if (level < kFirstLevel || level > kTopLevel)
    return MakeError(ErrorKind::kInvalidArgument, "level " + std::to_string(level) + " outside [" +
                                                      std::to_string(kFirstLevel) + ", " + std::to_string(kTopLevel) + "]");
  if (blocks.empty()) return MakeError(ErrorKind::kInvalidArgument, "region is empty");
  const int64_t w = blocks.max_x - blocks.min_x;
  // Chunks hold +-2^31 indices; blocks beyond them are unobserved.
  constexpr int64_t kLimit = int64_t{1} << 31;
  for (int64_t by = blocks.min_y; by < blocks.max_y; ++by) {
    float* row = out + (by - blocks.min_y) * w;
    if (level >= kChunkLevel) {
      for (int64_t bx = blocks.min_x; bx < blocks.max_x; ++bx) {
        const bool inside = std::abs(bx) < kLimit && std::abs(by) < kLimit;
        row[bx - blocks.min_x] = inside ? block(level, bx, by) : kNaN;
      }
      continue;
    }
    const int shift = kChunkLevel - level;
    const int64_t cy = by >> shift;
    const int y = static_cast<int>(by - (cy << shift));
    const Chunk* c = nullptr;
    int64_t c_cx = 0;
    bool looked = false;
    for (int64_t bx = blocks.min_x; bx < blocks.max_x; ++bx) {
      const int64_t cx = bx >> shift;
      if (!looked || cx != c_cx) {  // one lookup per chunk along the row
        c_cx = cx, looked = true, c = nullptr;
        if (std::abs(cx) < kLimit && std::abs(cy) < kLimit) {
          auto it = chunks_.find({static_cast<int32_t>(cx), static_cast<int32_t>(cy)});
          if (it != chunks_.end()) c = &it->second;
        }
      }
      row[bx - blocks.min_x] = c == nullptr ? kNaN : chunkBlock(*c, level, static_cast<int>(bx - (cx << shift)), y);
    }
  }
  return OkStatus();
}

void BlockMaxPyramid::clear() {
  chunks_.clear();
  for (auto& m : upper_) m.clear();
}

}  // namespace tessera
