#include "dds/FusionLivelinessListener.h"

#include <utility>

#include "dds/FusionWriterKey.h"

namespace tessera {

namespace dds = eprosima::fastdds::dds;

FusionLivelinessListener::FusionLivelinessListener(dds::DataReader& reader, dds::GuardCondition& wake)
    : reader_(reader), wake_(wake) {
  reader_.set_listener(this, dds::StatusMask::liveliness_changed());
}

FusionLivelinessListener::~FusionLivelinessListener() { reader_.set_listener(nullptr); }

void FusionLivelinessListener::on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& s) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    // alive_count_change > 0: a writer started or reasserted; < 0: it lost its
    // liveliness or was deleted. Either way the writer is last_publication_handle.
    if (s.alive_count_change != 0) events_.push_back({WriterKeyOf(s.last_publication_handle), s.alive_count_change > 0});
  }
  wake_.set_trigger_value(true);
}

std::vector<FusionLivelinessListener::Event> FusionLivelinessListener::take() {
  std::lock_guard<std::mutex> lock(mu_);
  return std::exchange(events_, {});
}

}  // namespace tessera
