// libFuzzer target for a sensor model from the wire all the way into the map: CDR
// deserialization of msg::SensorModel, DecodeSensorModel, then GridFuser::fuse with
// the cpu backend (its vector row kernels, chosen for this CPU) into an empty grid.
// The decoder's checks are per field; the fuser's footprint, sequence and warp see
// the combinations: a 2 pi fan of a thousand beams, an aperture of pi, a first range
// far out, a pose at the edge of the world.
//
// Beyond "no crash, no sanitizer report, no invariant check firing": a refused model
// leaves the grid empty and is counted once; an accepted one leaves every cell finite
// (or unknown) and within the clamp, and is counted as fused.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>


#include "SensorModelPubSubTypes.h"
#include "dds/SensorModelCodec.h"
#include "fusion/CpuWarp.h"
#include "fusion/GridFuser.h"
#include "tests/fuzz/FuzzCdr.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tessera::msg::SensorModel m;
  if (!tessera::fuzz::FromCdr<tessera::msg::SensorModelPubSubType>(data, size, m)) return 0;
  // Keeps an execution short: the decoder takes models of up to 2^24 cells.
  if (static_cast<uint64_t>(m.beam_count()) * m.cell_count() > (1u << 18)) return 0;
  auto sample = tessera::DecodeSensorModel(m);
  if (!sample) return 0;
  tessera::GridFuserOptions o;
  o.cell_m = 0.1;
  o.max_footprint_cells = 1e6;  // the same refusal as the default's, sooner
  tessera::CpuWarpOptions w;
  w.thread_count = 1;
  tessera::GridFuser fuser(o, std::make_unique<tessera::CpuWarp>(w));
  const tessera::Status st = fuser.fuse(*sample);
  const auto& c = fuser.counters();
  if (!st.ok()) {
    if (c.rejected != 1 || c.fused != 0 || fuser.grid().chunkCount() != 0 || st.error().message.empty()) std::abort();
    return 0;
  }
  if (c.fused != 1 || c.rejected != 0) std::abort();
  fuser.grid().forEachChunk([&](tessera::ChunkKey, const tessera::WorldGrid::Chunk& chunk) {
    for (const float v : chunk)
      if (!std::isnan(v) && !(std::abs(v) <= o.clamp_log_odds)) std::abort();
  });
  return 0;
}
