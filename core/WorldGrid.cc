#include "core/WorldGrid.h"

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

namespace {
// Adds n deltas into n cells of a chunk row: unknown (NaN) cells start at 0, a zero
// delta leaves its cell as it was (deltas are never NaN: the fuser rejects them).
// Branch-free, four cells at a time where SSE2 is there (the default -O2 build does
// not vectorise loops with a remainder).
uint64_t AddClamped(float* cells, const float* delta, int64_t n, float clamp) {
  uint64_t changed = 0;
  int64_t k = 0;
#if defined(__SSE2__)
  const __m128 hi = _mm_set1_ps(clamp), lo = _mm_set1_ps(-clamp), zero = _mm_setzero_ps();
  // Changed cells counted per lane (a moved lane's mask is -1), summed at the end: the
  // baseline x86-64 has no popcount instruction, and a libgcc call per 4 cells showed.
  __m128i moved_count = _mm_setzero_si128();
  for (; k + 4 <= n; k += 4) {
    const __m128 d = _mm_loadu_ps(delta + k), v = _mm_loadu_ps(cells + k);
    const __m128 known = _mm_cmpord_ps(v, v);
    const __m128 base = _mm_and_ps(v, known);  // NaN -> 0
    const __m128 sum = _mm_min_ps(_mm_max_ps(_mm_add_ps(base, d), lo), hi);
    const __m128 moved = _mm_cmpneq_ps(d, zero);
    _mm_storeu_ps(cells + k, _mm_or_ps(_mm_and_ps(moved, sum), _mm_andnot_ps(moved, v)));
    moved_count = _mm_sub_epi32(moved_count, _mm_castps_si128(moved));
  }
  alignas(16) uint32_t lanes[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), moved_count);
  changed += uint64_t{lanes[0]} + lanes[1] + lanes[2] + lanes[3];
#endif
  for (; k < n; ++k) {
    const float d = delta[k], v = cells[k];
    const float base = v == v ? v : 0.0f;
    if (d != 0.0f) {
      cells[k] = std::min(std::max(base + d, -clamp), clamp);
      ++changed;
    }
  }
  return changed;
}

bool AnyNonZero(const float* delta, int64_t n) {
  for (int64_t k = 0; k < n; ++k)
    if (delta[k] != 0.0f) return true;
  return false;
}
}  // namespace

uint64_t WorldGrid::addRuns(const CellRun* runs, size_t run_count, const float* values, float clamp) {
  uint64_t changed = 0;
  std::vector<Chunk*> row_chunks;  // chunks of the current band, by cx - band_cx0; null: not looked up yet
  size_t a = 0;
  while (a < run_count) {
    // One band: the runs whose rows fall in the same chunk row.
    const int32_t cy = ChunkOf(0, runs[a].iy).cy;
    size_t b = a;
    int64_t x_min = runs[a].x0, x_max = runs[a].x1;
    while (b < run_count && ChunkOf(0, runs[b].iy).cy == cy) {
      TESSERA_CHECK(runs[b].x0 <= runs[b].x1);
      x_min = std::min(x_min, runs[b].x0), x_max = std::max(x_max, runs[b].x1);
      ++b;
    }
    if (x_max <= x_min) {
      a = b;
      continue;
    }
    const int32_t cx0 = ChunkOf(x_min, 0).cx, cx1 = ChunkOf(x_max - 1, 0).cx;
    row_chunks.assign(static_cast<size_t>(cx1 - cx0 + 1), nullptr);
    for (size_t k = a; k < b; ++k) {
      const CellRun& r = runs[k];
      const int64_t ly = r.iy - int64_t{cy} * kChunkCells;
      for (int64_t x = r.x0; x < r.x1;) {
        const int32_t cx = ChunkOf(x, 0).cx;
        const int64_t chunk_x0 = int64_t{cx} * kChunkCells;
        const int64_t end = std::min(r.x1, chunk_x0 + kChunkCells);
        const float* delta = values + r.offset + static_cast<size_t>(x - r.x0);
        Chunk*& c = row_chunks[static_cast<size_t>(cx - cx0)];
        // A chunk is created (and marked dirty) only for a non-zero delta, as add() does.
        if (c == nullptr && AnyNonZero(delta, end - x)) {
          c = &chunk({cx, cy});
          dirty_.emplace(ChunkKey{cx, cy}, true);
        }
        if (c != nullptr) changed += AddClamped(c->data() + ly * kChunkCells + (x - chunk_x0), delta, end - x, clamp);
        x = end;
      }
    }
    a = b;
  }
  return changed;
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
