#pragma once
// What the fusion service queues and how it gets a model out of it. Models wait in
// fusion's queues in their wire form (a few KB) and are decoded only when fused, on
// the fuser's lanes: a decoded dense model is megabytes (dds/SensorModelCodec.h),
// and one per queued sample would not stay small at many sensors.
#include <cstddef>

#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

// A queued model's wire form; opaque to the service (the DDS adapter's is the IDL
// message, a test's may be a decoded sample).
class EncodedModel {
 public:
  virtual ~EncodedModel() = default;
};

// Decodes queued models, one slot per item of a batch (FusionServiceOptions::max_batch).
class FusionModelDecoder {
 public:
  virtual ~FusionModelDecoder() = default;
  // Decodes `model` into `slot`; the sample stays valid until the slot's next decode.
  // Called on the fuser's lane threads, each slot by one thread at a time.
  virtual Expected<const SensorModelSample*> decode(size_t slot, const EncodedModel& model) = 0;
};

}  // namespace tessera
