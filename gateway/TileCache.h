#pragma once
// A bounded cache of encoded tiles (pure, thread-safe): least recently used tiles
// go first once the bytes held would pass max_bytes.
//
// Freshness is the caller's part, through versions of the MapSource:
//  - invalidate(pyramid, regions, version) drops every tile of `pyramid` (all
//    zooms) whose cells meet a changed region, and records that the cache now
//    reflects the map as of `version`;
//  - insert(key, tile, rendered_at) refuses a tile rendered from a map older than
//    the last invalidation (it may have missed a change that the invalidation
//    already dropped), so a racing render can never leave a stale tile behind.
// Keys name the pyramid (Z and origin) as well as z/x/y: a tile rendered for a
// pyramid that has since moved is never served for the new one.
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/Expected.h"
#include "core/WorldGrid.h"
#include "gateway/MapSource.h"
#include "gateway/TilePyramid.h"

namespace tessera {

struct TileCacheOptions {
  size_t max_bytes = size_t{64} << 20;  // encoded bytes held; 0 disables the cache
  Status validate() const { return OkStatus(); }
};

struct TileKey {
  int max_zoom = 0;
  int64_t origin_x = 0, origin_top = 0;
  int z = 0, x = 0, y = 0;
  BlockReduction reduction = BlockReduction::kMax;
  bool operator==(const TileKey&) const = default;
};

struct TileKeyHash {
  size_t operator()(const TileKey& k) const;
};

struct CachedTile {
  std::string png;
  std::string etag;  // with its quotes, as sent
};

struct TileCacheStats {
  uint64_t hits = 0, misses = 0, insertions = 0, evictions = 0, invalidations = 0, refused = 0;
  size_t bytes = 0, entries = 0;
};

class TileCache {
 public:
  explicit TileCache(TileCacheOptions options = {});

  // nullptr on a miss; counts hits and misses.
  std::shared_ptr<const CachedTile> find(const TileKey& key);
  // Keeps `tile` unless rendered_at < the last invalidation's version (then it is
  // dropped and counted as refused) or it alone exceeds max_bytes.
  void insert(const TileKey& key, std::shared_ptr<const CachedTile> tile, uint64_t rendered_at);
  // Drops the tiles of `pyramid` meeting any region (cells, half-open) and tiles
  // of any other pyramid; the cache then reflects the map as of `version`.
  void invalidate(const TilePyramid& pyramid, const std::vector<CellBounds>& regions, uint64_t version);
  // Drops everything; the cache reflects the map as of `version`.
  void clear(uint64_t version);
  TileCacheStats stats() const;

 private:
  struct Entry {
    TileKey key;
    std::shared_ptr<const CachedTile> tile;
  };
  void eraseLocked(std::list<Entry>::iterator it);

  const TileCacheOptions options_;
  mutable std::mutex mu_;
  std::list<Entry> lru_;  // front: most recently used
  std::unordered_map<TileKey, std::list<Entry>::iterator, TileKeyHash> index_;
  uint64_t valid_from_ = 0;  // version of the last invalidation
  TileCacheStats stats_;
};

}  // namespace tessera
