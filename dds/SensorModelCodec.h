#pragma once
// Core SensorModelSample <-> tessera::msg::SensorModel (idl/SensorModel.idl).
// Encoding quantises log-odds to value_quantum (error <= quantum/2) and run-length
// encodes each beam up to its last non-zero cell. Decoding validates every size and
// field, so a malformed sample from the network is rejected whole with a reason.
#include <cstddef>

#include "SensorModel.h"
#include "core/Expected.h"
#include "core/PolarModel.h"

namespace tessera {

struct SensorModelCodecOptions {
  float value_quantum = 0.005f;  // log-odds per step: error <= 0.0025 (issue budget 0.01)
  Status validate() const;
};

// Quantised values saturate at ±kSaturatedQ, which decodes to ±infinity (a
// probability of exactly 0, possible with p_on = 1).
inline constexpr int kSaturatedQ = 32767;

Status EncodeSensorModel(const SensorModelSample& sample, const SensorModelCodecOptions& options,
                         msg::SensorModel& out);
Expected<SensorModelSample> DecodeSensorModel(const msg::SensorModel& in);

// Bytes of the serialized sample (CDR payload), for the wire-budget benchmark.
size_t SerializedSize(const msg::SensorModel& in);

}  // namespace tessera
