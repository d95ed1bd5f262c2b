#pragma once
// Fusion's participant listener: what discovery announces of every tessera/sensor_model
// writer's USER_DATA (its vehicle, core/VehicleName.h), queued for the fusion loop,
// which hands it to the service (FusionService::onWriterUserData) before it drains
// the models. Under DDS Security it also passes every announcement on to the
// WriterIdentityListener, which binds writers to their sensor ids.
//
// DDS calls it on a DDS thread, so it only queues, under its lock. It must be given
// to the participant when the participant is made (DdsContext::Create), so that no
// writer is discovered before it listens, and must outlive the participant.
#include <mutex>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include "fusion/SensorHealth.h"

namespace tessera {

class FusionDiscoveryListener final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  struct Event {
    WriterKey writer;
    bool removed = false;
    std::string user_data;  // as announced (discovered or changed); empty when removed
  };

  // `identity` (may be null: no DDS Security) hears every publisher announcement too;
  // it must outlive this listener.
  explicit FusionDiscoveryListener(eprosima::fastdds::dds::DomainParticipantListener* identity)
      : identity_(identity) {}
  FusionDiscoveryListener(const FusionDiscoveryListener&) = delete;
  FusionDiscoveryListener& operator=(const FusionDiscoveryListener&) = delete;

  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
  // The events since the last take, oldest first.
  std::vector<Event> take();

 private:
  eprosima::fastdds::dds::DomainParticipantListener* identity_;
  std::mutex mu_;
  std::vector<Event> events_;
};

}  // namespace tessera
