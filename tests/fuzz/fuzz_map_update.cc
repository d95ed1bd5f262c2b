// libFuzzer target for tessera/map_update samples as they come off the wire: CDR
// deserialization of msg::MapUpdate (idl/MapUpdate.idl), DecodeMapUpdate's
// validation (dds/MapUpdateCodec.h), then WorldMap::apply of what it accepts.
// Beyond "no crash, no sanitizer report": a rejected sample has a message, and an
// accepted one re-encodes to the same deltas and applies to the map without error
// (the decoder's checks are the map's).
//
// Built with -DTESSERA_FUZZ=ON; seeds in tests/fuzz/corpus/map_update (encoded
// samples written by make_map_update_corpus.cc):
//   build-fuzz/tests/fuzz/fuzz_map_update -max_total_time=60 tests/fuzz/corpus/map_update
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "MapUpdatePubSubTypes.h"
#include "dds/MapUpdateCodec.h"
#include "gateway/WorldMap.h"
#include "tests/fuzz/FuzzCdr.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tessera::msg::MapUpdate m;
  if (!tessera::fuzz::FromCdr<tessera::msg::MapUpdatePubSubType>(data, size, m, size_t{1} << 22)) return 0;
  auto u = tessera::DecodeMapUpdate(m, tessera::MapUpdateLimits{});
  if (!u) {
    if (u.error().message.empty()) std::abort();
    return 0;
  }
  tessera::msg::MapUpdate again;
  tessera::EncodeMapUpdate(*u, again);
  auto u2 = tessera::DecodeMapUpdate(again, tessera::MapUpdateLimits{});
  if (!u2 || u2->chunks.size() != u->chunks.size()) std::abort();
  for (size_t c = 0; c < u->chunks.size(); ++c)
    if (u2->chunks[c].delta != u->chunks[c].delta || u2->chunks[c].newly_observed != u->chunks[c].newly_observed)
      std::abort();
  tessera::WorldMap map(tessera::WorldMapOptions{});
  if (!map.apply(*u).ok()) std::abort();
  return 0;
}
