#pragma once
// A DDS writer's publication handle as fusion/SensorHealth.h's opaque WriterKey.
#include <algorithm>

#include <fastdds/rtps/common/InstanceHandle.h>

#include "fusion/SensorHealth.h"

namespace tessera {

inline WriterKey WriterKeyOf(const eprosima::fastrtps::rtps::InstanceHandle_t& h) {
  WriterKey k{};
  const eprosima::fastrtps::rtps::octet* p = h.value;
  std::copy(p, p + k.size(), k.begin());
  return k;
}

}  // namespace tessera
