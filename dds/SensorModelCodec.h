#pragma once
// Core SensorModelSample <-> tessera::msg::SensorModel (idl/SensorModel.idl).
// Encoding quantises log-odds to value_quantum (error <= quantum/2) and run-length
// encodes each beam up to its last non-zero cell. Decoding validates every size and
// field, so a malformed sample from the network is rejected whole with a reason.
#include <cstddef>
#include <vector>

#include "SensorModel.h"
#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

struct SensorModelCodecOptions {
  float value_quantum = 0.005f;  // log-odds per step: error <= 0.0025 (budget 0.01: docs/benchmarks.md)
  Status validate() const;
};

// Quantised values saturate at ±kSaturatedQ, which decodes to ±infinity (a
// probability of exactly 0, possible with p_on = 1).
inline constexpr int kSaturatedQ = 32767;

// Decoding refuses models of more cells (beams x radial cells) than this, before
// allocating (core/PolarModel.h).
inline constexpr uint64_t kMaxSensorModelCells = kMaxPolarModelCells;

Status EncodeSensorModel(const SensorModelSample& sample, const SensorModelCodecOptions& options,
                         msg::SensorModel& out);
Expected<SensorModelSample> DecodeSensorModel(const msg::SensorModel& in);

// The same decoding for a stream of samples, without a dense model per sample: a
// 361 x 1,639 model is 2.4 MB, and allocating and zeroing it for every sample cost
// more than warping it (docs/fusion.md, "Decode"). The decoder keeps one sample and reuses its model
// while the geometry repeats (every sample of a sensor type does): it zeroes only
// the cells the previous sample wrote and writes only the cells this sample's runs
// cover, i.e. work in proportion to the wire size, not to the dense model.
class SensorModelDecoder {
 public:
  // Decodes into sample(); on error sample() holds nothing usable (the previous
  // sample is gone too) until the next successful decode.
  Status decode(const msg::SensorModel& in);
  const SensorModelSample& sample() const { return sample_; }

 private:
  SensorModelSample sample_;
  std::vector<int> written_;  // per beam of sample_.model: cells [0, written_[b]) may be non-zero
};

// What decides where a model can touch the world grid (fusion/ModelFootprint.h),
// read from the wire without decoding its cells: the content filter that gives a
// fusion shard only the models that can touch its chunks runs it for every model
// and shard at the writer. SectorFootprint(beams, informative_range_m,
// T_world_sensor, cell_m) is ModelFootprint() of the decoded model, bit for bit.
struct ModelReach {
  BeamGeometry beams;
  Pose2 T_world_vehicle, T_world_sensor;
  double informative_range_m = 0.0;  // PolarModel::informativeRange() of the decoded model
};
// An error wherever DecodeSensorModel refuses the sample.
Expected<ModelReach> ReadModelReach(const msg::SensorModel& in);

// Bytes of the serialized sample (CDR payload), for the wire-budget benchmark.
size_t SerializedSize(const msg::SensorModel& in);

}  // namespace tessera
