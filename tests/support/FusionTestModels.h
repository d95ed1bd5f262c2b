#pragma once
// Models for FusionService tests without a wire format: the "encoded" model carries the
// decoded sample itself, and the decoder hands it back (or refuses it when marked).
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "core/Expected.h"
#include "core/PolarModel.h"
#include "fusion/FusionModelDecoder.h"

namespace tessera::testing_models {

struct TestModel final : EncodedModel {
  SensorModelSample sample;
  bool malformed = false;
};

class TestDecoder final : public FusionModelDecoder {
 public:
  Expected<const SensorModelSample*> decode(size_t, const EncodedModel& model) override {
    const auto& m = static_cast<const TestModel&>(model);
    if (m.malformed) return MakeError(ErrorKind::kInvalidArgument, "test: malformed");
    return &m.sample;
  }
};

// For services whose tests never decode.
class NoDecoder final : public FusionModelDecoder {
 public:
  Expected<const SensorModelSample*> decode(size_t, const EncodedModel&) override {
    return MakeError(ErrorKind::kInvalidArgument, "not used");
  }
};

// One beam, four cells of log-odds 1 over 1 m, from the origin.
inline std::unique_ptr<TestModel> OneBeamModel(const std::string& id, uint64_t seq) {
  auto m = std::make_unique<TestModel>();
  m->sample.sensor_id = id;
  m->sample.sequence = seq;
  m->sample.model = PolarModel({0.0, 0.0, 1, M_PI / 2}, {0.0, 1.0, 4});
  for (int i = 0; i < 4; ++i) m->sample.model.at(0, i) = 1.0f;
  return m;
}

}  // namespace tessera::testing_models
