#include "dds/DdsContext.h"

#include <chrono>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <thread>

namespace tessera {

namespace {
const char* TopicName(TopicKind k) {
  switch (k) {
    case TopicKind::kSensorModel: return kSensorModelTopic;
    case TopicKind::kGrid: return kGridTopic;
    case TopicKind::kFusionStatus: return kFusionStatusTopic;
    case TopicKind::kRos2Scan: return kRos2ScanTopic;
  }
  return "";
}

// The one place where Tessera's QoS is decided.
enum class Side { kWriter, kReader };

template <class Qos>
void ApplyTopicQos(TopicKind k, Side side, Qos& q) {
  q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  switch (k) {
    case TopicKind::kSensorModel:
      // KEEP_ALL on both sides: a reader whose history is full stops acknowledging,
      // and the writer's write() then blocks (up to max_blocking_time) and fails
      // visibly, so no accepted model is overwritten unread. 64 models per sensor
      // bound the memory (about 6 s of a 10 Hz sensor).
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_ALL_HISTORY_QOS;
      q.resource_limits().max_samples_per_instance = 64;
      q.resource_limits().max_instances = side == Side::kWriter ? 1 : 4096;
      q.resource_limits().max_samples = 64 * q.resource_limits().max_instances;
      q.resource_limits().allocated_samples = 64;
      break;
    case TopicKind::kGrid:
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
      // One instance per 64x64 chunk: 1,000,000 chunks is 4e9 cells, far beyond any map here.
      q.resource_limits().max_instances = 1000000;
      q.resource_limits().max_samples_per_instance = 1;
      q.resource_limits().max_samples = 1000000;
      q.resource_limits().allocated_samples = 256;
      break;
    case TopicKind::kFusionStatus:
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
      break;
    case TopicKind::kRos2Scan:
      q.reliability().kind = side == Side::kReader ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 10;
      break;
  }
}

void ApplyWriterTimes(dds::DataWriterQos& q) {
  // Acknowledgements ride on heartbeats (default every 3 s); a blocked writer and
  // wait_for_acknowledgments should not wait that long on loopback or a LAN.
  q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100 * 1000 * 1000);
  q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 500 * 1000 * 1000);
}
}  // namespace

Status DdsOptions::validate() const {
  if (domain_id < 0 || domain_id > 232) return MakeError(ErrorKind::kInvalidArgument, "domain_id must be in 0..232");
  if (socket_buffer_bytes < 65536) return MakeError(ErrorKind::kInvalidArgument, "socket_buffer_bytes must be >= 65536");
  return OkStatus();
}

Expected<std::unique_ptr<DdsContext>> DdsContext::Create(const DdsOptions& options) {
  if (auto s = options.validate(); !s) return s.error();
  dds::DomainParticipantQos pqos = dds::PARTICIPANT_QOS_DEFAULT;
  pqos.name(options.participant_name);
  if (options.transport == TransportKind::kUdp) {
    pqos.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->sendBufferSize = static_cast<uint32_t>(options.socket_buffer_bytes);
    udp->receiveBufferSize = static_cast<uint32_t>(options.socket_buffer_bytes);
    pqos.transport().user_transports.push_back(udp);
  }
  pqos.transport().send_socket_buffer_size = static_cast<uint32_t>(options.socket_buffer_bytes);
  pqos.transport().listen_socket_buffer_size = static_cast<uint32_t>(options.socket_buffer_bytes);
  std::unique_ptr<DdsContext> ctx(new DdsContext());
  ctx->participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(options.domain_id, pqos);
  if (ctx->participant_ == nullptr)
    return MakeError(ErrorKind::kEnvironment, "cannot create a DDS participant on domain " + std::to_string(options.domain_id));
  ctx->publisher_ = ctx->participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  ctx->subscriber_ = ctx->participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (ctx->publisher_ == nullptr || ctx->subscriber_ == nullptr)
    return MakeError(ErrorKind::kEnvironment, "cannot create a DDS publisher/subscriber");
  return ctx;
}

DdsContext::~DdsContext() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

Expected<dds::Topic*> DdsContext::topic(const std::string& name, dds::TypeSupport& type) {
  if (auto* existing = participant_->find_topic(name, eprosima::fastrtps::Duration_t(0, 0))) return existing;
  if (participant_->find_type(type.get_type_name()).empty() && type.register_type(participant_) != ReturnCode_t::RETCODE_OK)
    return MakeError(ErrorKind::kEnvironment, "cannot register DDS type " + type.get_type_name());
  dds::Topic* t = participant_->create_topic(name, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) return MakeError(ErrorKind::kEnvironment, "cannot create DDS topic " + name);
  return t;
}

Expected<dds::DataWriter*> DdsContext::createWriter(TopicKind kind, dds::TypeSupport type) {
  return createWriterOn(kind, TopicName(kind), type);
}

Expected<dds::DataReader*> DdsContext::createReader(TopicKind kind, dds::TypeSupport type) {
  return createReaderOn(kind, TopicName(kind), type);
}

Expected<dds::DataWriter*> DdsContext::createWriterOn(TopicKind kind, const std::string& topic_name,
                                                      dds::TypeSupport type) {
  auto t = topic(topic_name, type);
  if (!t) return t.error();
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  ApplyTopicQos(kind, Side::kWriter, q);
  ApplyWriterTimes(q);
  // Large samples (grid chunks) go out asynchronously so a write never blocks on fragmentation.
  q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  dds::DataWriter* w = publisher_->create_datawriter(*t, q);
  if (w == nullptr) return MakeError(ErrorKind::kEnvironment, "cannot create DDS writer on " + topic_name);
  return w;
}

Expected<dds::DataReader*> DdsContext::createReaderOn(TopicKind kind, const std::string& topic_name,
                                                      dds::TypeSupport type) {
  auto t = topic(topic_name, type);
  if (!t) return t.error();
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  ApplyTopicQos(kind, Side::kReader, q);
  dds::DataReader* r = subscriber_->create_datareader(*t, q);
  if (r == nullptr) return MakeError(ErrorKind::kEnvironment, "cannot create DDS reader on " + topic_name);
  return r;
}

bool WaitForMatch(dds::DataWriter* writer, int count, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    dds::PublicationMatchedStatus st;
    if (writer->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK && st.current_count >= count) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

}  // namespace tessera
