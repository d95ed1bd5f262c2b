#pragma once
// tessera/map_update in core terms (the wire form is idl/MapUpdate.idl, the codec
// dds/MapUpdateCodec.h): world-aligned log-odds DELTAS of the 64x64 chunks of
// core/WorldGrid.h that changed between two publications of the fusion process.
//
// Per cell: delta = (clamped value now) - (value at the previous publication),
// an unknown cell counting as 0 on either side; 0 where the cell did not change.
// A consumer that holds the values of the previous publication gets those of this
// one by adding the deltas (float: within rounding, never quantised). Cells that
// became observed are flagged separately, so an observed 0 is told from unknown.
//
// MapDeltaTracker is fusion's side: it remembers what was last published per chunk
// and turns the grid's current chunks into deltas. Pure: no DDS.
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/WorldGrid.h"

namespace tessera {

struct ChunkDelta {
  static constexpr int kCells = WorldGrid::kChunkCells * WorldGrid::kChunkCells;
  static_assert(WorldGrid::kChunkCells == 64, "newly_observed holds one 64-bit word per chunk row");

  ChunkKey key;
  // Fusion's tessera/grid revision of this chunk in the same publication (the
  // GridChunk with this key and revision holds the absolute values this delta leads to).
  uint64_t revision = 0;
  // The revision of the publication this delta starts from; 0: none (the chunk's
  // first publication, or its first after fusion evicted it): from unknown.
  uint64_t previous_revision = 0;
  std::vector<float> delta;  // kCells, row-major (row = y), 0 where unchanged
  // Bit x of word y: cell (x, y) of the chunk was unknown at the previous
  // publication and is observed now.
  std::array<uint64_t, WorldGrid::kChunkCells> newly_observed{};

  bool newlyObserved(int x, int y) const { return (newly_observed[static_cast<size_t>(y)] >> x) & 1u; }
  int newlyObservedCount() const {
    int n = 0;
    for (uint64_t w : newly_observed) n += std::popcount(w);
    return n;
  }
  // The cells of this chunk: [cx*64, cx*64+64) x [cy*64, cy*64+64).
  CellBounds cells() const {
    const int64_t n = WorldGrid::kChunkCells;
    return {key.cx * n, key.cy * n, key.cx * n + n, key.cy * n + n};
  }
};

struct MapUpdate {
  uint64_t session_id = 0;  // random per fusion process (never 0)
  uint64_t sequence = 0;    // 1, 2, 3, ... per sample within a session
  int64_t stamp_ns = 0;     // fusion's wall clock at publication
  double cell_m = 0.0;      // metres per cell; must equal the consumer's
  float clamp_log_odds = 7.0f;  // fusion's clamp: |value| <= clamp, so |delta| <= 2 clamp
  std::vector<ChunkDelta> chunks;
};

class MapDeltaTracker {
 public:
  // Fills `out` with the delta from the last published `now` of `key` (none: all
  // unknown) to `now` (kCells values, NaN = unknown), remembers `now` as published,
  // and returns whether any cell changed (value or observed state).
  bool diff(ChunkKey key, const float* now, uint64_t revision, ChunkDelta& out) {
    Published& p = published_[key];
    std::vector<float>& before = p.values;
    if (before.empty()) before.assign(ChunkDelta::kCells, WorldGrid::kUnknown);
    out.key = key;
    out.revision = revision;
    out.previous_revision = p.revision;
    out.delta.assign(ChunkDelta::kCells, 0.0f);
    out.newly_observed.fill(0);
    bool changed = false;
    for (int i = 0; i < ChunkDelta::kCells; ++i) {
      const float b = before[static_cast<size_t>(i)], n = now[i];
      const bool b_known = !std::isnan(b), n_known = !std::isnan(n);
      // A known cell never becomes unknown in fusion's grid; if it did, the delta
      // takes it to 0 (what the consumer counts unknown as).
      const float d = (n_known ? n : 0.0f) - (b_known ? b : 0.0f);
      if (d != 0.0f) {
        out.delta[static_cast<size_t>(i)] = d;
        changed = true;
      }
      if (n_known && !b_known) {
        out.newly_observed[static_cast<size_t>(i / WorldGrid::kChunkCells)] |= uint64_t{1} << (i % WorldGrid::kChunkCells);
        changed = true;
      }
      before[static_cast<size_t>(i)] = n;
    }
    if (changed) p.revision = revision;
    return changed;
  }
  // The chunk left fusion's grid (evicted): its next publication starts from unknown.
  void forget(ChunkKey key) { published_.erase(key); }
  size_t chunkCount() const { return published_.size(); }

 private:
  struct Published {
    std::vector<float> values;  // NaN = unknown
    uint64_t revision = 0;      // of the last delta sent
  };
  std::unordered_map<ChunkKey, Published, ChunkKeyHash> published_;
};

}  // namespace tessera
