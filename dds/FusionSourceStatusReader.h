#pragma once
// Fusion's tessera/source_status input: every sensor process's own counters
// (idl/SourceStatus.idl), handed to FusionService::onSourceStatus, which keeps the
// newest per sensor and reports it with the sensor. Under DDS Security a sample is
// accepted only from the writer whose partition names its sensor_id, as sensor
// models are (dds/SensorIdentity.h); a mismatch is refused and counted as an
// identity mismatch.
#include <cstddef>

#include <fastdds/dds/subscriber/DataReader.hpp>

#include "SourceStatus.h"  // generated from idl/SourceStatus.idl
#include "dds/SensorIdentity.h"
#include "fusion/FusionService.h"

namespace tessera {

class FusionSourceStatusReader {
 public:
  // `bindings` (DDS Security; null without it): each writer's bound sensor id.
  explicit FusionSourceStatusReader(eprosima::fastdds::dds::DataReader& reader,
                                    const WriterBindings* bindings = nullptr)
      : reader_(reader), bindings_(bindings) {}
  FusionSourceStatusReader(const FusionSourceStatusReader&) = delete;
  FusionSourceStatusReader& operator=(const FusionSourceStatusReader&) = delete;

  // Takes what has arrived, at most kMaxPerDrain samples (keep last 1 per sensor:
  // one per sensor at most, bounded by the reader's instances), and hands it over.
  void drain(FusionService& service);

  static constexpr size_t kMaxPerDrain = 4096;

 private:
  eprosima::fastdds::dds::DataReader& reader_;
  const WriterBindings* bindings_;
  msg::SourceStatus sample_;
};

}  // namespace tessera
