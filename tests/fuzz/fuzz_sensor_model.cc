// libFuzzer target for what fusion does with bytes from the network: CDR
// deserialisation of tessera::msg::SensorModel (Fast CDR, as the DDS reader does)
// and DecodeSensorModel's validation. An accepted sample must be self-consistent, and
// ReadModelReach (the fusion shards' content filter reads the footprint with it,
// without decoding cells) must accept exactly what the decoder accepts and agree
// with the decoded model on everything the footprint depends on.
#include <cstdint>
#include <cstdlib>

#include "SensorModelPubSubTypes.h"
#include "dds/SensorModelCodec.h"
#include "tests/fuzz/FuzzCdr.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tessera::msg::SensorModel m;
  if (!tessera::fuzz::FromCdr<tessera::msg::SensorModelPubSubType>(data, size, m)) return 0;
  auto s = tessera::DecodeSensorModel(m);
  auto reach = tessera::ReadModelReach(m);
  if (s.ok() != reach.ok()) std::abort();
  if (s) {
    if (s->model.beams().beam_count != static_cast<int>(m.beam_count())) std::abort();
    if (!s->model.beams().validate().ok() || !s->model.radial().validate().ok()) std::abort();
    // Bit for bit: the filter and the fuser must judge a model's footprint alike.
    const tessera::Pose2 p = s->T_world_sensor();
    if (reach->informative_range_m != s->model.informativeRange() || reach->T_world_sensor.x_m != p.x_m ||
        reach->T_world_sensor.y_m != p.y_m || reach->T_world_sensor.yaw_rad != p.yaw_rad ||
        reach->beams.beam_count != s->model.beams().beam_count ||
        reach->beams.first_angle_rad != s->model.beams().first_angle_rad ||
        reach->beams.angle_increment_rad != s->model.beams().angle_increment_rad ||
        reach->beams.beam_aperture_rad != s->model.beams().beam_aperture_rad)
      std::abort();
  }
  return 0;
}
