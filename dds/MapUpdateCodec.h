#pragma once
// core MapUpdate <-> tessera::msg::MapUpdate (idl/MapUpdate.idl), with validation.
// Decoding checks everything a stranger could get wrong and rejects the whole
// sample on the first problem (nothing of it reaches the map).
#include "MapUpdate.h"  // generated from idl/MapUpdate.idl
#include "core/Expected.h"
#include "core/MapUpdate.h"

namespace tessera {

// Limits a decoded sample must respect.
struct MapUpdateLimits {
  double cell_m = 0.05;             // the sample's cell_m must equal this (relative 1e-9)
  float max_clamp_log_odds = 100.0f;  // the sample's clamp must lie in (0, this]
  size_t max_chunks = 1024;         // per sample (fusion sends at most kMaxChunksPerMapUpdate, fusion/FusionService.h)
  // |cx|, |cy| <= this: cells stay within +-2^29, inside what the wavelet map covers.
  int32_t max_abs_chunk_index = 1 << 23;
  Status validate() const;
};

void EncodeMapUpdate(const MapUpdate& in, msg::MapUpdate& out);

// kInconsistent (sizes, runs, duplicate chunks), kOutOfRange (chunk keys, a negative
// stamp, |delta| > 2 * clamp, cell size), kInvalidArgument (non-finite values, session 0, sequence 0).
Expected<MapUpdate> DecodeMapUpdate(const msg::MapUpdate& in, const MapUpdateLimits& limits);

}  // namespace tessera
