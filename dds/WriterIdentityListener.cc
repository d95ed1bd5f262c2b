#include "dds/WriterIdentityListener.h"

#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <string>

#include "dds/DdsContext.h"
#include "dds/FusionWriterKey.h"

namespace tessera {

void WriterIdentityListener::on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                                    eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  using Info = eprosima::fastrtps::rtps::WriterDiscoveryInfo;
  const auto& w = info.info;
  // The topics whose samples fusion checks against their writer's sensor id: models
  // and source statuses (writer GUIDs are unique, so one binding map holds both).
  const std::string topic = w.topicName().to_string();
  if (topic != kSensorModelTopic && topic != kSourceStatusTopic) return;
  // The key a sample's SampleInfo::publication_handle gives (dds/FusionWriterKey.h).
  const WriterBindings::Key key = WriterKeyOf(eprosima::fastrtps::rtps::InstanceHandle_t(w.guid()));
  switch (info.status) {
    case Info::DISCOVERED_WRITER: bindings_.onDiscovered(key, w.m_qos.m_partition.names()); break;
    case Info::CHANGED_QOS_WRITER: bindings_.onQosChanged(key, w.m_qos.m_partition.names()); break;
    case Info::REMOVED_WRITER: bindings_.onRemoved(key); break;
  }
}

}  // namespace tessera
