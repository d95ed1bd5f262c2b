#include "gateway/WorldGridMapSource.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/Check.h"
#include "core/IntegerDivision.h"

namespace tessera {

namespace {

constexpr int64_t kC = WorldGrid::kChunkCells;


// Block index * 2^level in cells, saturated to what int32 chunk keys can hold
// (beyond that no cell exists, so the clamp changes no answer).
int64_t BlockToCell(int64_t block, int level) {
  constexpr int64_t kLim = (int64_t{1} << 31) * kC + kC;
  constexpr int64_t kBig = int64_t{1} << 61;  // level <= 40: kBig >> level >= 2^21, no overflow below
  const int64_t b = std::clamp(block, -(kBig >> level), kBig >> level);
  return std::clamp(b * (int64_t{1} << level), -kLim, kLim);
}

}  // namespace

Status WorldGridMapSourceOptions::validate() const {
  if (change_log_entries < 1) return MakeError(ErrorKind::kInvalidArgument, "change_log_entries must be >= 1");
  return OkStatus();
}

WorldGridMapSource::WorldGridMapSource(double cell_m, WorldGridMapSourceOptions options)
    : cell_m_(cell_m), options_(options), grid_(cell_m) {
  TESSERA_CHECK(cell_m > 0);
  TESSERA_CHECK(options_.validate().ok());
}

void WorldGridMapSource::growBoundsLocked(int64_t ix, int64_t iy) {
  observed_ = Union(observed_, CellBounds{ix, iy, ix + 1, iy + 1});
}

void WorldGridMapSource::summarizeLocked(const CellBounds& cells) {
  if (cells.empty()) return;
  constexpr int64_t kMin = std::numeric_limits<int32_t>::min(), kMax = std::numeric_limits<int32_t>::max();
  const int64_t kx0 = std::clamp(FloorDiv(cells.min_x, kC), kMin, kMax);
  const int64_t kx1 = std::clamp(FloorDiv(cells.max_x - 1, kC), kMin, kMax);
  const int64_t ky0 = std::clamp(FloorDiv(cells.min_y, kC), kMin, kMax);
  const int64_t ky1 = std::clamp(FloorDiv(cells.max_y - 1, kC), kMin, kMax);
  const uint64_t nx = static_cast<uint64_t>(kx1 - kx0 + 1), ny = static_cast<uint64_t>(ky1 - ky0 + 1);
  const uint64_t chunks = grid_.chunkCount();
  if (nx <= chunks && ny <= chunks && nx * ny <= chunks) {
    for (int64_t ky = ky0; ky <= ky1; ++ky)
      for (int64_t kx = kx0; kx <= kx1; ++kx) {
        const ChunkKey k{static_cast<int32_t>(kx), static_cast<int32_t>(ky)};
        if (grid_.findChunk(k) != nullptr) summarizeLocked(k);
      }
  } else {
    std::vector<ChunkKey> keys;
    grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk&) {
      if (k.cx >= kx0 && k.cx <= kx1 && k.cy >= ky0 && k.cy <= ky1) keys.push_back(k);
    });
    for (const ChunkKey& k : keys) summarizeLocked(k);
  }
}

void WorldGridMapSource::summarizeLocked(ChunkKey key) {
  const WorldGrid::Chunk* c = grid_.findChunk(key);
  if (c == nullptr) return;
  ChunkSummary& s = summaries_[key];
  const int64_t bx = int64_t{key.cx} * kC, by = int64_t{key.cy} * kC;
  // Level 1 from the cells (and the bounds from the observed ones), then each level
  // from the one below.
  for (int l = 1; l <= kSummaryLevels; ++l) {
    const int64_t n = kC >> l;
    s.sum[l - 1].assign(static_cast<size_t>(n * n), 0.0);
    s.count[l - 1].assign(static_cast<size_t>(n * n), 0);
  }
  CellBounds seen{kC, kC, -1, -1};
  for (int64_t y = 0; y < kC; ++y)
    for (int64_t x = 0; x < kC; ++x) {
      const float v = (*c)[static_cast<size_t>(y * kC + x)];
      if (std::isnan(v)) continue;
      seen = {std::min(seen.min_x, x), std::min(seen.min_y, y), std::max(seen.max_x, x), std::max(seen.max_y, y)};
      const size_t i = static_cast<size_t>((y >> 1) * (kC >> 1) + (x >> 1));
      s.sum[0][i] += v;
      ++s.count[0][i];
    }
  if (seen.max_x >= 0) {
    growBoundsLocked(bx + seen.min_x, by + seen.min_y);
    growBoundsLocked(bx + seen.max_x, by + seen.max_y);
  }
  for (int l = 2; l <= kSummaryLevels; ++l) {
    const int64_t n = kC >> l, below = n * 2;
    for (int64_t y = 0; y < below; ++y)
      for (int64_t x = 0; x < below; ++x) {
        const size_t from = static_cast<size_t>(y * below + x), to = static_cast<size_t>((y >> 1) * n + (x >> 1));
        s.sum[l - 1][to] += s.sum[l - 2][from];
        s.count[l - 1][to] += s.count[l - 2][from];
      }
  }
}

void WorldGridMapSource::recordLocked(const CellBounds& changed) {
  ++version_;
  log_.push_back({version_, changed});
  while (log_.size() > options_.change_log_entries) log_.pop_front();
}

void WorldGridMapSource::add(int64_t ix, int64_t iy, float delta, float clamp) {
  std::unique_lock lock(mu_);
  grid_.add(ix, iy, delta, clamp);
  summarizeLocked(WorldGrid::ChunkOf(ix, iy));
  recordLocked({ix, iy, ix + 1, iy + 1});
}

void WorldGridMapSource::setChunk(ChunkKey key, const float* values) {
  std::unique_lock lock(mu_);
  grid_.setChunk(key, values);
  summarizeLocked(key);
  const int64_t bx = int64_t{key.cx} * kC, by = int64_t{key.cy} * kC;
  recordLocked({bx, by, bx + kC, by + kC});
}

void WorldGridMapSource::apply(const CellBounds& changed, const std::function<void(WorldGrid&)>& mutate) {
  std::unique_lock lock(mu_);
  mutate(grid_);
  summarizeLocked(changed);
  recordLocked(changed);
}

void WorldGridMapSource::setStatus(nlohmann::json status) {
  std::unique_lock lock(mu_);
  status_ = std::move(status);
}

void WorldGridMapSource::read(const std::function<void(const WorldGrid&)>& f) const {
  std::shared_lock lock(mu_);
  f(grid_);
}

CellBounds WorldGridMapSource::bounds() const {
  std::shared_lock lock(mu_);
  return observed_;
}

uint64_t WorldGridMapSource::version() const {
  std::shared_lock lock(mu_);
  return version_;
}

MapChanges WorldGridMapSource::changesSince(uint64_t version) const {
  std::shared_lock lock(mu_);
  MapChanges c;
  c.version = version_;
  if (version >= version_) return c;
  // Entries hold versions oldest first, consecutive; the log reaches back to v when
  // it still holds version v + 1.
  if (log_.empty() || log_.front().version > version + 1) {
    c.everything = true;
    return c;
  }
  for (auto it = log_.rbegin(); it != log_.rend() && it->version > version; ++it) c.regions.push_back(it->cells);
  return c;
}

nlohmann::json WorldGridMapSource::status() const {
  std::shared_lock lock(mu_);
  return status_;
}

Status WorldGridMapSource::readLevel(int level, const CellBounds& blocks, BlockReduction reduction, float* out) const {
  if (level < 0 || level > 40) {
    return MakeError(ErrorKind::kInvalidArgument, "level " + std::to_string(level) + " outside [0, 40]");
  }
  if (blocks.empty()) return MakeError(ErrorKind::kInvalidArgument, "empty block region");
  const uint64_t w = static_cast<uint64_t>(blocks.max_x) - static_cast<uint64_t>(blocks.min_x);
  const uint64_t h = static_cast<uint64_t>(blocks.max_y) - static_cast<uint64_t>(blocks.min_y);
  if (w > (uint64_t{1} << 28) || h > (uint64_t{1} << 28) || w * h > (uint64_t{1} << 28)) {
    return MakeError(ErrorKind::kInvalidArgument, "block region of " + std::to_string(w) + " x " +
                                                      std::to_string(h) + " is too large to read at once");
  }
  std::vector<double> sum(w * h, 0.0);
  std::vector<uint32_t> count(w * h, 0);
  // kMax: the maxima too, from the cells (the summaries hold sums only).
  const bool walls = reduction == BlockReduction::kMax && level > 0;
  std::vector<float> maxima(walls ? w * h : 0, std::numeric_limits<float>::quiet_NaN());
  // The region in cells (saturated: no chunk exists beyond the int32 key range).
  const int64_t cx_min = BlockToCell(blocks.min_x, level), cx_max = BlockToCell(blocks.max_x, level);
  const int64_t cy_min = BlockToCell(blocks.min_y, level), cy_max = BlockToCell(blocks.max_y, level);

  std::shared_lock lock(mu_);
  // Entries of level m = min(level, 6) inside each chunk: cells (m = 0) or the
  // chunk's summary; an entry lies wholly inside or outside the (level-aligned) region.
  const int m = walls ? 0 : std::min(level, kSummaryLevels);
  const auto visit = [&](ChunkKey k, const WorldGrid::Chunk& c) {
    const int64_t bx = int64_t{k.cx} * kC, by = int64_t{k.cy} * kC;
    const int64_t x0 = std::max(cx_min, bx), x1 = std::min(cx_max, bx + kC);
    const int64_t y0 = std::max(cy_min, by), y1 = std::min(cy_max, by + kC);
    if (x1 <= x0 || y1 <= y0) return;
    const int64_t n = kC >> m;
    const ChunkSummary* sm = nullptr;
    if (m > 0) {
      const auto it = summaries_.find(k);
      if (it == summaries_.end()) {  // a chunk apply() created outside its region: cell by cell
        for (int64_t y = y0; y < y1; ++y)
          for (int64_t x = x0; x < x1; ++x) {
            const float v = c[static_cast<size_t>((y - by) * kC + (x - bx))];
            if (std::isnan(v)) continue;
            const size_t i = static_cast<size_t>((y >> level) - blocks.min_y) * w + static_cast<size_t>((x >> level) - blocks.min_x);
            sum[i] += v;
            ++count[i];
            if (walls) maxima[i] = std::fmax(maxima[i], v);
          }
        return;
      }
      sm = &it->second;
    }
    for (int64_t ey = (y0 - by) >> m; ey < ((y1 - by - 1) >> m) + 1; ++ey) {
      const int64_t cy = by + (ey << m);
      const size_t row = static_cast<size_t>((cy >> level) - blocks.min_y) * w;  // >>: floor (C++20)
      for (int64_t ex = (x0 - bx) >> m; ex < ((x1 - bx - 1) >> m) + 1; ++ex) {
        const int64_t cx = bx + (ex << m);
        const size_t i = row + static_cast<size_t>((cx >> level) - blocks.min_x);
        const size_t e = static_cast<size_t>(ey * n + ex);
        if (sm == nullptr) {
          const float v = c[e];
          if (std::isnan(v)) continue;
          sum[i] += v;
          ++count[i];
          if (walls) maxima[i] = std::fmax(maxima[i], v);
        } else {
          sum[i] += sm->sum[m - 1][e];
          count[i] += sm->count[m - 1][e];
        }
      }
    }
  };
  if (cx_max > cx_min && cy_max > cy_min) {
    constexpr int64_t kMin = std::numeric_limits<int32_t>::min(), kMax = std::numeric_limits<int32_t>::max();
    const int64_t kx0 = std::clamp(FloorDiv(cx_min, kC), kMin, kMax), kx1 = std::clamp(FloorDiv(cx_max - 1, kC), kMin, kMax);
    const int64_t ky0 = std::clamp(FloorDiv(cy_min, kC), kMin, kMax), ky1 = std::clamp(FloorDiv(cy_max - 1, kC), kMin, kMax);
    const uint64_t nx = static_cast<uint64_t>(kx1 - kx0 + 1), ny = static_cast<uint64_t>(ky1 - ky0 + 1);
    // A coarse region over a sparse map spans far more chunk slots than chunks exist:
    // then walking the chunks is cheaper than looking every slot up.
    const uint64_t chunks = grid_.chunkCount();
    if (nx <= chunks && ny <= chunks && nx * ny <= chunks) {
      for (int64_t ky = ky0; ky <= ky1; ++ky)
        for (int64_t kx = kx0; kx <= kx1; ++kx) {
          const ChunkKey k{static_cast<int32_t>(kx), static_cast<int32_t>(ky)};
          if (const WorldGrid::Chunk* c = grid_.findChunk(k)) visit(k, *c);
        }
    } else {
      grid_.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) {
        if (k.cx >= kx0 && k.cx <= kx1 && k.cy >= ky0 && k.cy <= ky1) visit(k, c);
      });
    }
  }
  lock.unlock();
  for (size_t i = 0; i < w * h; ++i)
    out[i] = count[i] == 0 ? std::numeric_limits<float>::quiet_NaN()
                           : static_cast<float>(sum[i] / static_cast<double>(count[i]));
  if (walls)
    for (size_t i = 0; i < w * h; ++i)
      if (maxima[i] >= kWallLogOdds) out[i] = maxima[i];
  return OkStatus();
}

}  // namespace tessera
