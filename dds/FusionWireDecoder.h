#pragma once
// The fusion service's queued models as the DDS adapter gives them: the IDL message
// as taken from tessera/sensor_model, decoded on the fuser's lanes by one
// SensorModelDecoder per batch slot (each reuses its dense model from sample to
// sample: no dense model allocated per sample, dds/SensorModelCodec.h).
#include <cstddef>
#include <vector>

#include "SensorModel.h"  // generated from idl/SensorModel.idl
#include "dds/SensorModelCodec.h"
#include "fusion/FusionModelDecoder.h"

namespace tessera {

struct FusionWireModel final : EncodedModel {
  explicit FusionWireModel(msg::SensorModel m) : wire(std::move(m)) {}
  msg::SensorModel wire;
};

class FusionWireDecoder final : public FusionModelDecoder {
 public:
  explicit FusionWireDecoder(size_t slots) : decoders_(slots) {}
  // `model` must be a FusionWireModel (the only kind FusionModelReader queues).
  Expected<const SensorModelSample*> decode(size_t slot, const EncodedModel& model) override;

 private:
  std::vector<SensorModelDecoder> decoders_;
};

}  // namespace tessera
