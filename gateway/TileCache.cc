#include "gateway/TileCache.h"

#include <algorithm>
#include <functional>

namespace tessera {

size_t TileKeyHash::operator()(const TileKey& k) const {
  size_t h = std::hash<int64_t>()(k.origin_x) * 31 + std::hash<int64_t>()(k.origin_top);
  for (int v : {k.max_zoom, k.z, k.x, k.y, static_cast<int>(k.reduction)}) h = h * 1000003u ^ std::hash<int>()(v);
  return h;
}

TileCache::TileCache(TileCacheOptions options) : options_(options) {}

std::shared_ptr<const CachedTile> TileCache::find(const TileKey& key) {
  std::lock_guard lock(mu_);
  const auto it = index_.find(key);
  if (it == index_.end()) {
    ++stats_.misses;
    return nullptr;
  }
  ++stats_.hits;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->tile;
}

void TileCache::eraseLocked(std::list<Entry>::iterator it) {
  stats_.bytes -= it->tile->png.size();
  index_.erase(it->key);
  lru_.erase(it);
}

void TileCache::insert(const TileKey& key, std::shared_ptr<const CachedTile> tile, uint64_t rendered_at) {
  if (!tile) return;
  std::lock_guard lock(mu_);
  if (rendered_at < valid_from_) {
    ++stats_.refused;
    return;
  }
  if (tile->png.size() > options_.max_bytes) return;
  if (const auto it = index_.find(key); it != index_.end()) eraseLocked(it->second);
  lru_.push_front({key, std::move(tile)});
  index_.emplace(key, lru_.begin());
  stats_.bytes += lru_.front().tile->png.size();
  ++stats_.insertions;
  while (stats_.bytes > options_.max_bytes && !lru_.empty()) {
    eraseLocked(std::prev(lru_.end()));
    ++stats_.evictions;
  }
}

void TileCache::invalidate(const TilePyramid& p, const std::vector<CellBounds>& regions, uint64_t version) {
  std::lock_guard lock(mu_);
  valid_from_ = std::max(valid_from_, version);
  for (auto it = lru_.begin(); it != lru_.end();) {
    const TileKey& k = it->key;
    bool drop = k.max_zoom != p.maxZoom() || k.origin_x != p.originX() || k.origin_top != p.originTop();
    if (!drop) {
      auto cells = p.tileCells(k.z, k.x, k.y);
      drop = !cells.ok();
      for (size_t i = 0; !drop && i < regions.size(); ++i) {
        const CellBounds& r = regions[i];
        const CellBounds& c = cells->cells;
        drop = r.min_x < c.max_x && c.min_x < r.max_x && r.min_y < c.max_y && c.min_y < r.max_y;
      }
    }
    if (drop) {
      ++stats_.invalidations;
      eraseLocked(it++);
    } else {
      ++it;
    }
  }
}

void TileCache::clear(uint64_t version) {
  std::lock_guard lock(mu_);
  valid_from_ = std::max(valid_from_, version);
  stats_.invalidations += lru_.size();
  lru_.clear();
  index_.clear();
  stats_.bytes = 0;
}

TileCacheStats TileCache::stats() const {
  std::lock_guard lock(mu_);
  TileCacheStats s = stats_;
  s.entries = lru_.size();
  return s;
}

}  // namespace tessera
