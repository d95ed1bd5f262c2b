#pragma once
// `bench wavelet --method live`: a log's scans through the code a running system
// runs, without DDS, into the world map a gateway would hold at the end.
//
// The path, stage by stage, each the live one's own class:
//   - laser: LaserPipeline with LaserModelBuilder's default options (what `tessera
//     laser --log` builds), stamped and encoded (EncodeSensorModel, the default
//     codec: log-odds quantised) as SensorModelPublisher does;
//   - fusion: FusionService with `tessera fusion`'s default options and the cpu
//     backend on one lane (its grid does not depend on the lane count), decoding
//     through FusionWireDecoder; its FusionClock reads the scan's stamp, so grid
//     chunks and their deltas are published at publish_hz of log time (a replay at
//     the recorded pace), or advances 1 / replay_hz per scan (a fast replay, whose
//     publications hold many scans each); far chunks are evicted as in a live run;
//   - gateway: each publication's tessera/grid chunks and tessera/map_update samples
//     encoded (GridCodec, MapUpdateCodec) and handed to MapFeed over a WorldMap that
//     seeds from tessera/grid, the deltas first, then the chunks, as one wake of the
//     gateway's loop takes them. The world map compacts its tree as the gateway's does
//     (WorldMapOptions' defaults).
// What a replay differs in from a live run: no transport (no sample is lost, and
// every publication reaches the gateway before the next one), and the clock is the
// log's.
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include "components/LaserScan.h"
#include "core/Expected.h"
#include "core/WorldGrid.h"
#include "fusion/FusionService.h"
#include "gateway/WorldMap.h"

namespace tessera {

struct WaveletLiveOptions {
  double cell_m = 0.05;
  // Scans per second of fusion's clock; 0: the log's stamps (the recorded pace).
  double replay_hz = 0.0;
  // Fusion's options but for cell_m (set from the one above): `tessera fusion`'s defaults.
  FusionServiceOptions fusion;
  Status validate() const;
};

// Per publication (a batch of deltas the gateway applied), in log order.
struct WaveletLivePublication {
  int64_t scans = 0;  // scans fused since the previous publication
  double fuse_ms = 0.0;  // fusion's encode, decode, warp and add of those scans
  double apply_ms = 0.0;  // the gateway's decode and apply of the publication
};

class WaveletLiveReplay {
 public:
  static Expected<std::unique_ptr<WaveletLiveReplay>> Create(const WaveletLiveOptions& options);
  ~WaveletLiveReplay();

  // One scan of the log, in log order: modelled, fused, and whatever fusion publishes
  // at the scan's stamp applied to the world map. Errors: the map's or fusion's own
  // failures (a scan fusion rejects is counted, not an error).
  Status addScan(const LaserScan& scan);
  // The end of the log: fusion's finish() (what is queued, a last publication).
  Status finish();

  const WorldMap& worldMap() const;
  // Fusion's grid now (evicted chunks gone).
  const WorldGrid& fusionGrid() const;
  // The last value fusion published on tessera/grid of every cell, evicted chunks
  // included (one evicted and seen again starts from unknown in fusion: where its new
  // chunk is unknown the cell keeps what was published before). The gateway holds
  // these values in the chunks fusion never evicted; in the others it adds the new
  // evidence onto the old (gateway/WorldMap.h), so it differs.
  const WorldGrid& publishedGrid() const;
  // Whether fusion evicted the chunk at some point of the replay.
  bool everEvicted(ChunkKey key) const;
  const std::vector<WaveletLivePublication>& publications() const;
  uint64_t scansFused() const;
  uint64_t scansRejected() const;  // by the model builder or by fusion
  uint64_t chunksEvicted() const;

 private:
  struct Impl;
  explicit WaveletLiveReplay(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
