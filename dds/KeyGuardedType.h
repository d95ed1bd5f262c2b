#pragma once
// A generated PubSubType whose getKey may be called from several threads at once.
//
// fastddsgen 2.x's PubSubType::getKey serializes the key into a buffer and runs an
// MD5 state that are members of the type object (m_keyBuffer, m_md5), and every
// DataWriter of a participant shares that one object (a type is registered once per
// participant). Threads writing at once then get each other's, or garbled, instance
// handles (tests/dds/KeyGuardedTypeTest.cc's loop shows it on the bare type). A
// sensor-model writer holds one instance (dds/DdsContext.cc, max_instances 1), so a
// write under a wrong handle finds no room and Fast DDS refuses it at once with
// RETCODE_TIMEOUT (our reading of its DataWriterHistory; not traced inside the
// library). Seen in `tessera bench fusion` (50 writers, a thread each, one
// participant) as writes refused at once (docs/fusion.md). Serialising getKey costs
// one uncontended lock per write; serialize() and deserialize() use the caller's
// payload and need none.
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>

#include "SensorModelPubSubTypes.h"

namespace tessera {

template <class PubSubType> class KeyGuardedType final : public PubSubType {
public:
  bool getKey(void *data, eprosima::fastrtps::rtps::InstanceHandle_t *handle,
              bool force_md5 = false) override {
    std::lock_guard<std::mutex> lock(mu_);
    return PubSubType::getKey(data, handle, force_md5);
  }

private:
  std::mutex mu_;
};

// The sensor-model type as every process registers it: one place, so that no
// writer or reader of tessera/sensor_model gets the bare generated type.
inline eprosima::fastdds::dds::TypeSupport SensorModelTypeSupport() {
  return eprosima::fastdds::dds::TypeSupport(new KeyGuardedType<msg::SensorModelPubSubType>());
}

}  // namespace tessera
