#include "dds/FusionWireDecoder.h"

#include "core/Check.h"

namespace tessera {

Expected<const SensorModelSample*> FusionWireDecoder::decode(size_t slot, const EncodedModel& model) {
  TESSERA_CHECK(slot < decoders_.size());
  SensorModelDecoder& d = decoders_[slot];
  if (Status st = d.decode(static_cast<const FusionWireModel&>(model).wire); !st) return st.error();  // malformed
  return &d.sample();
}

}  // namespace tessera
