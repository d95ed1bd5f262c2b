#include "dds/FusionDiscoveryListener.h"

#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <utility>

#include "dds/DdsContext.h"
#include "dds/FusionWriterKey.h"

namespace tessera {

void FusionDiscoveryListener::on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                                     eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  using Info = eprosima::fastrtps::rtps::WriterDiscoveryInfo;
  const auto& w = info.info;
  if (w.topicName().to_string() == kSensorModelTopic) {
    Event e;
    // The key a sample's SampleInfo::publication_handle gives (dds/FusionWriterKey.h).
    e.writer = WriterKeyOf(eprosima::fastrtps::rtps::InstanceHandle_t(w.guid()));
    e.removed = info.status == Info::REMOVED_WRITER;
    if (!e.removed) {
      const auto& bytes = w.m_qos.m_userData.data_vec();
      e.user_data.assign(bytes.begin(), bytes.end());
    }
    std::lock_guard<std::mutex> lock(mu_);
    events_.push_back(std::move(e));
  }
  if (identity_ != nullptr) identity_->on_publisher_discovery(participant, std::move(info));
}

std::vector<FusionDiscoveryListener::Event> FusionDiscoveryListener::take() {
  std::lock_guard<std::mutex> lock(mu_);
  return std::exchange(events_, {});
}

}  // namespace tessera
