#pragma once
// The fusion reader's liveliness listener. DDS calls it on a DDS thread, so it only
// queues the events and wakes the fusion loop, which takes them (take()) and hands
// them to the service on its own thread.
//
// RAII: it attaches itself to the reader when made and detaches in its destructor,
// so no path destroys it while the reader points at it. The reader must outlive it
// (dds/FusionNode.h declares it after the context that owns the reader).
#include <mutex>
#include <vector>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include "fusion/SensorHealth.h"

namespace tessera {

class FusionLivelinessListener final : public eprosima::fastdds::dds::DataReaderListener {
 public:
  struct Event {
    WriterKey writer;
    bool alive;
  };

  // `wake` is triggered after each event queued; it must outlive the listener.
  FusionLivelinessListener(eprosima::fastdds::dds::DataReader& reader, eprosima::fastdds::dds::GuardCondition& wake);
  ~FusionLivelinessListener() override;
  FusionLivelinessListener(const FusionLivelinessListener&) = delete;
  FusionLivelinessListener& operator=(const FusionLivelinessListener&) = delete;

  void on_liveliness_changed(eprosima::fastdds::dds::DataReader* reader,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& status) override;
  // The events since the last take, oldest first.
  std::vector<Event> take();

 private:
  eprosima::fastdds::dds::DataReader& reader_;
  eprosima::fastdds::dds::GuardCondition& wake_;
  std::mutex mu_;
  std::vector<Event> events_;
};

}  // namespace tessera
