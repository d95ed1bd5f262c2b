#pragma once
// Fusion's participant listener: the partitions of every tessera/sensor_model and
// tessera/source_status writer as discovery announces them, stored in WriterBindings (dds/SensorIdentity.h). DDS
// calls it on a DDS thread, so it only stores, under the bindings' lock. It must be
// given to the participant when the participant is made (DdsContext::Create), so
// that no writer is discovered before it listens, and must outlive the participant.
#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include "dds/SensorIdentity.h"

namespace tessera {

class WriterIdentityListener final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  explicit WriterIdentityListener(WriterBindings& bindings) : bindings_(bindings) {}
  WriterIdentityListener(const WriterIdentityListener&) = delete;
  WriterIdentityListener& operator=(const WriterIdentityListener&) = delete;

  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;

 private:
  WriterBindings& bindings_;
};

}  // namespace tessera
