#pragma once
// The fusion service's input: tessera/sensor_model, taken one DDS instance (one
// sensor) at a time, so that each sensor's queue room decides how much of it leaves
// DDS (fusion/SensorQueues.h: a back-pressure sensor's rest stays in its writer's
// KEEP_ALL history and its write() blocks).
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "SensorModel.h"  // generated from idl/SensorModel.idl
#include "dds/SensorIdentity.h"
#include "fusion/FusionService.h"

namespace tessera {

class FusionModelReader {
 public:
  // `bindings` (DDS Security; null without it): every sample's sensor_id must be its
  // writer's bound id, or the sample is refused and counted (dds/SensorIdentity.h).
  explicit FusionModelReader(eprosima::fastdds::dds::DataReader& reader, const WriterBindings* bindings = nullptr);
  FusionModelReader(const FusionModelReader&) = delete;
  FusionModelReader& operator=(const FusionModelReader&) = delete;

  // Takes what the service has room for from every instance and hands it over.
  void drain(FusionService& service);

 private:
  void resetTake();
  // Takes up to `max` samples of one instance; returns how many it took.
  size_t takeInstance(FusionService& service, const eprosima::fastdds::dds::InstanceHandle_t& h, size_t max,
                      int64_t now_wall, int64_t now_mono);
  void accept(FusionService& service, msg::SensorModel& m, const eprosima::fastdds::dds::SampleInfo& info,
              int64_t now_wall, int64_t now_mono);

  eprosima::fastdds::dds::DataReader& reader_;
  const WriterBindings* bindings_;
  eprosima::fastdds::dds::LoanableSequence<msg::SensorModel> take_seq_;
  eprosima::fastdds::dds::SampleInfoSeq take_infos_;
  std::map<eprosima::fastdds::dds::InstanceHandle_t, std::string> instance_sensor_;
};

}  // namespace tessera
