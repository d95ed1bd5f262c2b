#include "core/WorldGrid.h"

#include <algorithm>

#include "core/Check.h"

namespace tessera {

namespace {
int32_t FloorDiv(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return static_cast<int32_t>(q);
}
}  // namespace

WorldGrid::WorldGrid(double cell_m) : cell_m_(cell_m) { TESSERA_CHECK(cell_m > 0.0); }

ChunkKey WorldGrid::ChunkOf(int64_t ix, int64_t iy) {
  return {FloorDiv(ix, kChunkCells), FloorDiv(iy, kChunkCells)};
}

float WorldGrid::get(int64_t ix, int64_t iy) const {
  const ChunkKey k = ChunkOf(ix, iy);
  const Chunk* c = findChunk(k);
  if (c == nullptr) return kUnknown;
  const int64_t lx = ix - int64_t{k.cx} * kChunkCells, ly = iy - int64_t{k.cy} * kChunkCells;
  return (*c)[static_cast<size_t>(ly * kChunkCells + lx)];
}

void WorldGrid::add(int64_t ix, int64_t iy, float delta, float clamp) {
  if (delta == 0.0f) return;
  const ChunkKey k = ChunkOf(ix, iy);
  Chunk& c = chunk(k);
  const int64_t lx = ix - int64_t{k.cx} * kChunkCells, ly = iy - int64_t{k.cy} * kChunkCells;
  float& v = c[static_cast<size_t>(ly * kChunkCells + lx)];
  const float base = std::isnan(v) ? 0.0f : v;
  v = std::clamp(base + delta, -clamp, clamp);
  dirty_.emplace(k, true);
}

void WorldGrid::setChunk(ChunkKey key, const float* values) {
  Chunk& c = chunk(key);
  std::copy(values, values + kChunkCells * kChunkCells, c.begin());
  dirty_.emplace(key, true);
}

const WorldGrid::Chunk* WorldGrid::findChunk(ChunkKey key) const {
  auto it = chunks_.find(key);
  return it == chunks_.end() ? nullptr : &it->second;
}

WorldGrid::Chunk& WorldGrid::chunk(ChunkKey key) {
  auto it = chunks_.find(key);
  if (it != chunks_.end()) return it->second;
  return chunks_.emplace(key, Chunk(kChunkCells * kChunkCells, kUnknown)).first->second;
}

std::vector<ChunkKey> WorldGrid::takeDirty() {
  std::vector<ChunkKey> out;
  out.reserve(dirty_.size());
  for (const auto& [k, _] : dirty_) out.push_back(k);
  dirty_.clear();
  std::sort(out.begin(), out.end());
  return out;
}

CellBounds WorldGrid::bounds() const {
  if (chunks_.empty()) return {};
  CellBounds b{INT64_MAX, INT64_MAX, INT64_MIN, INT64_MIN};
  for (const auto& [k, _] : chunks_) {
    b.min_x = std::min<int64_t>(b.min_x, int64_t{k.cx} * kChunkCells);
    b.min_y = std::min<int64_t>(b.min_y, int64_t{k.cy} * kChunkCells);
    b.max_x = std::max<int64_t>(b.max_x, (int64_t{k.cx} + 1) * kChunkCells);
    b.max_y = std::max<int64_t>(b.max_y, (int64_t{k.cy} + 1) * kChunkCells);
  }
  return b;
}

}  // namespace tessera
