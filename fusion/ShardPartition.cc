#include "fusion/ShardPartition.h"

#include <algorithm>
#include <charconv>
#include <string>

#include "core/Check.h"
#include "core/IntegerDivision.h"

namespace tessera {

Status ShardPartitionOptions::validate() const {
  if (shard_count < 1 || shard_count > kMaxShards)
    return MakeError(ErrorKind::kInvalidArgument, "shard count must be in [1, " + std::to_string(kMaxShards) +
                                                      "], got " + std::to_string(shard_count));
  if (shard_index < 0 || shard_index >= shard_count)
    return MakeError(ErrorKind::kInvalidArgument, "shard index must be in [0, " + std::to_string(shard_count) +
                                                      "), got " + std::to_string(shard_index));
  // Beyond 2^16 chunks a super-tile is wider than the world coordinates the fuser
  // accepts (GridFuser.h: 1e7 m), and the cell arithmetic below stays far from int64's end.
  if (super_tile_chunks < 1 || super_tile_chunks > 65536)
    return MakeError(ErrorKind::kInvalidArgument,
                     "super_tile_chunks must be in [1, 65536], got " + std::to_string(super_tile_chunks));
  return OkStatus();
}

namespace {
// A decimal number of digits only (no sign, no space), as from_chars reads it.
bool ParseCount(std::string_view text, int* out) {
  if (text.empty() || text.size() > 6) return false;
  for (char c : text)
    if (c < '0' || c > '9') return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return ec == std::errc() && end == text.data() + text.size();
}
}  // namespace

Expected<ShardPartitionOptions> ParseShardPartition(std::string_view text) {
  const std::string quoted = "'" + std::string(text.substr(0, 32)) + "'";
  const size_t slash = text.find('/');
  ShardPartitionOptions o;
  if (slash == std::string_view::npos || !ParseCount(text.substr(0, slash), &o.shard_index) ||
      !ParseCount(text.substr(slash + 1), &o.shard_count))
    return MakeError(ErrorKind::kParse, "shard " + quoted + " is not I/N (shard I of N, e.g. 0/2)");
  if (auto s = o.validate(); !s)
    return MakeError(ErrorKind::kInvalidArgument, "shard " + quoted + ": " + s.error().message);
  return o;
}

uint64_t SuperTileHash(int32_t sx, int32_t sy) {
  uint64_t z = (static_cast<uint64_t>(static_cast<uint32_t>(sx)) << 32) | static_cast<uint32_t>(sy);
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

int ShardOfSuperTile(int32_t sx, int32_t sy, int shard_count) {
  return static_cast<int>(SuperTileHash(sx, sy) % static_cast<uint64_t>(shard_count));
}

ShardPartition::ShardPartition(ShardPartitionOptions options)
    : o_(options), tile_cells_(int64_t{WorldGrid::kChunkCells} * options.super_tile_chunks) {
  TESSERA_CHECK(o_.validate().ok());
}

int ShardPartition::shardOfChunk(ChunkKey key) const {
  const int64_t sx = FloorDiv(key.cx, o_.super_tile_chunks), sy = FloorDiv(key.cy, o_.super_tile_chunks);
  return ShardOfSuperTile(static_cast<int32_t>(sx), static_cast<int32_t>(sy), o_.shard_count);
}

ShardPartition::TileRange ShardPartition::tilesOf(const CellBounds& c) const {
  return {FloorDiv(c.min_x, tile_cells_), FloorDiv(c.min_y, tile_cells_), FloorDiv(c.max_x - 1, tile_cells_),
          FloorDiv(c.max_y - 1, tile_cells_)};
}

ShardSet ShardPartition::shardsTouching(const CellBounds& cells) const {
  ShardSet set;
  if (cells.empty()) return set;
  const TileRange t = tilesOf(cells);
  const size_t all = static_cast<size_t>(o_.shard_count);
  for (int64_t sy = t.sy0; sy <= t.sy1; ++sy)
    for (int64_t sx = t.sx0; sx <= t.sx1; ++sx) {
      const int shard = ShardOfSuperTile(static_cast<int32_t>(sx), static_cast<int32_t>(sy), o_.shard_count);
      set.set(static_cast<size_t>(shard));
      if (set.count() == all) return set;
    }
  return set;
}

bool ShardPartition::touches(const CellBounds& cells) const {
  if (cells.empty()) return false;
  const TileRange t = tilesOf(cells);
  for (int64_t sy = t.sy0; sy <= t.sy1; ++sy)
    for (int64_t sx = t.sx0; sx <= t.sx1; ++sx)
      if (ownsTile(sx, sy)) return true;
  return false;
}

void ShardPartition::ownedBands(const CellBounds& cells, std::vector<CellBounds>& out) const {
  out.clear();
  if (cells.empty()) return;
  const TileRange t = tilesOf(cells);
  for (int64_t sy = t.sy0; sy <= t.sy1; ++sy) {
    int64_t last = t.sx1;
    while (last >= t.sx0 && !ownsTile(last, sy)) --last;
    if (last < t.sx0) continue;
    out.push_back({cells.min_x, std::max(cells.min_y, sy * tile_cells_), std::min(cells.max_x, (last + 1) * tile_cells_),
                   std::min(cells.max_y, (sy + 1) * tile_cells_)});
  }
}

void ShardPartition::clipRuns(const std::vector<CellRun>& runs, std::vector<CellRun>& out) const {
  out.clear();
  for (const CellRun& r : runs) {
    if (r.x1 <= r.x0) continue;
    const int64_t sy = FloorDiv(r.iy, tile_cells_);
    for (int64_t x = r.x0; x < r.x1;) {
      const int64_t sx = FloorDiv(x, tile_cells_);
      const int64_t end = std::min(r.x1, (sx + 1) * tile_cells_);
      if (ownsTile(sx, sy)) {
        // Two owned tiles side by side keep the run whole.
        if (!out.empty() && out.back().iy == r.iy && out.back().x1 == x &&
            out.back().offset + static_cast<size_t>(x - out.back().x0) == r.offset + static_cast<size_t>(x - r.x0))
          out.back().x1 = end;
        else
          out.push_back({r.iy, x, end, r.offset + static_cast<size_t>(x - r.x0)});
      }
      x = end;
    }
  }
}

}  // namespace tessera
