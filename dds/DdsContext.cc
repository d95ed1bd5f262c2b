#include "dds/DdsContext.h"

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fstream>
#include <sstream>
#include <thread>

namespace tessera {

namespace {
const char* TopicName(TopicKind k) {
  switch (k) {
    case TopicKind::kSensorModel: return kSensorModelTopic;
    case TopicKind::kGrid: return kGridTopic;
    case TopicKind::kFusionStatus: return kFusionStatusTopic;
    case TopicKind::kRos2Scan: return kRos2ScanTopic;
    case TopicKind::kSensorStatus: return kSensorStatusTopic;
    case TopicKind::kRos2Map: return kRos2MapTopic;
    case TopicKind::kRos2MapUpdates: return kRos2MapUpdatesTopic;
    case TopicKind::kMapUpdate: return kMapUpdateTopic;
    case TopicKind::kRos2Tf: return kRos2TfTopic;
    case TopicKind::kRos2TfStatic: return kRos2TfStaticTopic;
    case TopicKind::kRos2Odometry: return kRos2OdometryTopic;
    case TopicKind::kRos2Image: return kRos2DepthImageTopic;
    case TopicKind::kRos2CameraInfo: return kRos2DepthCameraInfoTopic;
    case TopicKind::kSourceStatus: return kSourceStatusTopic;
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
      // visibly, so no accepted model is overwritten unread. 16 models per sensor
      // on each side (fusion queues more itself, fusion/SensorQueues.h): enough to
      // keep a fast replay streaming, and a live sensor that fusion cannot keep up
      // with times out after ~3 s of a 10 Hz sensor instead of 13 s, so fusion
      // learns sooner to treat it newest-wins (fusion/FusionService.h, OverflowMode).
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_ALL_HISTORY_QOS;
      q.resource_limits().max_samples_per_instance = 16;
      q.resource_limits().max_instances = side == Side::kWriter ? 1 : 4096;
      q.resource_limits().max_samples = 16 * q.resource_limits().max_instances;
      q.resource_limits().allocated_samples = 16;
      // Sensor health:
      // MANUAL_BY_TOPIC liveliness with a 1 s lease: every write asserts it, so
      // fusion hears within about 1 s that a sensor stopped writing or its process
      // died (even by SIGKILL), and marks it stale (fusion/SensorHealth.h).
      // Not AUTOMATIC: in Fast DDS 2.9 any live AUTOMATIC writer asserts every
      // other AUTOMATIC writer's liveliness (eProsima/Fast-DDS#4373, fixed in 2.10+
      // by #4501), so with two sensors a killed one never lost liveliness here.
      // Offered and requested leases are equal, so every sensor matches every fusion.
      q.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
      q.liveliness().lease_duration = eprosima::fastrtps::Duration_t(1, 0);
      q.liveliness().announcement_period = eprosima::fastrtps::Duration_t(0, 250 * 1000 * 1000);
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
    case TopicKind::kSensorStatus:
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
      q.resource_limits().max_instances = 4096;  // sensors
      q.resource_limits().max_samples_per_instance = 1;
      q.resource_limits().max_samples = 4096;
      q.resource_limits().allocated_samples = 64;
      break;
    case TopicKind::kRos2Map:
      // REP 2003 map QoS: a late rviz2/nav2 gets the current map at once.
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
      break;
    case TopicKind::kRos2MapUpdates:
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 64;
      break;
    case TopicKind::kMapUpdate:
      // Deltas must all arrive, in order (reliable); a restarted gateway gets the
      // recent ones again (transient local, keep last), skips what its saved file
      // already holds and applies the rest (docs/persistence.md).
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = kMapUpdateHistoryDepth;
      q.resource_limits().max_instances = 1;
      q.resource_limits().max_samples_per_instance = kMapUpdateHistoryDepth;
      q.resource_limits().max_samples = kMapUpdateHistoryDepth;
      q.resource_limits().allocated_samples = 16;
      break;
    case TopicKind::kRos2Tf:
      // tf2_ros's /tf QoS (DynamicBroadcasterQoS / DynamicListenerQoS).
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 100;
      break;
    case TopicKind::kRos2TfStatic:
      // tf2_ros's /tf_static QoS: each broadcaster keeps its latest TFMessage (all its
      // static transforms) for late joiners; a reader keeps 100 so that the messages of
      // many broadcasters (one instance: the type has no key) are not overwritten
      // before they are taken.
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = side == Side::kWriter ? 1 : 100;
      break;
    case TopicKind::kRos2Odometry:
      q.reliability().kind = side == Side::kReader ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 50;
      break;
    case TopicKind::kRos2Image:
    case TopicKind::kRos2CameraInfo:
      // Sensor-data QoS (rmw_qos_profile_sensor_data): a best-effort reader matches
      // best-effort and reliable drivers alike; a frame late is a frame lost.
      q.reliability().kind = side == Side::kReader ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
      q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 5;
      break;
    case TopicKind::kSourceStatus:
      q.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
      q.resource_limits().max_instances = 4096;  // sensors
      q.resource_limits().max_samples_per_instance = 1;
      q.resource_limits().max_samples = 4096;
      q.resource_limits().allocated_samples = 64;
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
  return security.validate();
}

Status SecurityOptions::validate() const {
  if (dir.empty() != name.empty())
    return MakeError(ErrorKind::kInvalidArgument, "DDS Security needs both a directory and an identity name, or neither");
  // The name becomes part of file names: no path separators or dot-dot tricks.
  for (const char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_')
      return MakeError(ErrorKind::kInvalidArgument,
                       "DDS Security identity name '" + name + "' may only hold letters, digits, '-' and '_'");
  return OkStatus();
}

namespace {
// The value of attribute `key` in one start tag, or empty.
std::string TagAttribute(const std::string& tag, const std::string& key) {
  for (size_t at = tag.find(key); at != std::string::npos; at = tag.find(key, at + 1)) {
    size_t q = at + key.size();
    if (at == 0 || !std::isspace(static_cast<unsigned char>(tag[at - 1]))) continue;
    while (q < tag.size() && std::isspace(static_cast<unsigned char>(tag[q]))) ++q;
    if (q >= tag.size() || tag[q] != '=') continue;
    for (++q; q < tag.size() && std::isspace(static_cast<unsigned char>(tag[q]));) ++q;
    if (q >= tag.size() || (tag[q] != '"' && tag[q] != '\'')) continue;
    const size_t close = tag.find(tag[q], q + 1);
    if (close != std::string::npos) return tag.substr(q + 1, close - q - 1);
  }
  return {};
}

// The profile_name of the participant marked is_default_profile="true" in an XML
// text that Fast DDS has already accepted (so its tags are well formed). Fast DDS
// keeps one default across every file a process loads, the last one parsed; this
// takes the file's own, so which file was loaded first does not matter.
std::string DefaultParticipantProfile(const std::string& xml) {
  for (size_t pos = xml.find('<'); pos != std::string::npos; pos = xml.find('<', pos)) {
    if (xml.compare(pos, 4, "<!--") == 0) {
      pos = xml.find("-->", pos);
      continue;
    }
    const size_t end = xml.find('>', pos);
    if (end == std::string::npos) break;
    const std::string tag = xml.substr(pos, end - pos);
    pos = end;
    if (tag.rfind("<participant", 0) != 0 || tag.size() < 13 || !std::isspace(static_cast<unsigned char>(tag[12])))
      continue;
    if (TagAttribute(tag, "is_default_profile") == "true") return TagAttribute(tag, "profile_name");
  }
  return {};
}

// The participant QoS of a profile file: transports and discovery as the file says.
// Topic QoS never comes from here (ApplyTopicQos decides it), so a file that also
// carries publisher or subscriber profiles changes nothing else.
Expected<dds::DomainParticipantQos> ProfileQos(const std::string& file, const std::string& name) {
  std::ifstream in(file);
  if (!in) return MakeError(ErrorKind::kEnvironment, "cannot read the DDS profile file " + file);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(file) != ReturnCode_t::RETCODE_OK)
    return MakeError(ErrorKind::kEnvironment, "the DDS profile file " + file + " is not a valid Fast DDS profile file");
  std::string profile = name;
  if (profile.empty()) {
    std::stringstream text;
    text << in.rdbuf();
    profile = DefaultParticipantProfile(text.str());
    if (profile.empty())
      return MakeError(ErrorKind::kEnvironment, "the DDS profile file " + file +
                                                    " has no participant profile with is_default_profile=\"true\"; "
                                                    "give a profile name");
  }
  dds::DomainParticipantQos q;
  if (factory->get_participant_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK)
    return MakeError(ErrorKind::kEnvironment, "no participant profile '" + profile + "' in the DDS profile file " + file);
  return q;
}
}  // namespace

namespace {
// DDS Security's participant properties (Fast DDS's builtin plugins; Debian's
// libfastrtps 2.9 is built with them, SECURITY.md). Every file must be readable
// here, so that a typo is a clear error rather than a participant Fast DDS refuses
// with only a log line.
Status ApplySecurity(const SecurityOptions& sec, dds::DomainParticipantQos& pqos) {
  auto& props = pqos.properties().properties();
  for (const auto& p : props)
    if (p.name().rfind("dds.sec.", 0) == 0)
      return MakeError(ErrorKind::kInvalidArgument, "the DDS profile sets " + p.name() +
                                                        "; DDS Security comes from --security-dir only");
  if (sec.dir.empty()) return OkStatus();
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::absolute(sec.dir, ec);
  if (ec) return MakeError(ErrorKind::kEnvironment, "DDS Security directory " + sec.dir + ": " + ec.message());
  auto file = [&](const std::string& leaf) -> Expected<std::string> {
    const std::filesystem::path f = dir / leaf;
    if (!std::ifstream(f))
      return MakeError(ErrorKind::kEnvironment, "DDS Security: cannot read " + f.string() +
                                                    " (deploy/security/make-test-ca.sh writes the layout)");
    return "file://" + f.string();
  };
  const std::pair<const char*, std::string> files[] = {
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", "identity_ca.pem"},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", sec.name + ".cert.pem"},
      {"dds.sec.auth.builtin.PKI-DH.private_key", sec.name + ".key.pem"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", "permissions_ca.pem"},
      {"dds.sec.access.builtin.Access-Permissions.governance", "governance.p7s"},
      {"dds.sec.access.builtin.Access-Permissions.permissions", "permissions.p7s"},
  };
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  for (const auto& [property, leaf] : files) {
    auto uri = file(leaf);
    if (!uri) return uri.error();
    props.emplace_back(property, *uri);
  }
  // Optional: the identity CA's revocation list (make-test-ca.sh --revoke), checked
  // against every peer's certificate during the handshake and against our own.
  if (std::filesystem::exists(dir / "identity_crl.pem")) {
    auto uri = file("identity_crl.pem");
    if (!uri) return uri.error();
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_crl", *uri);
  }
  return OkStatus();
}
}  // namespace

Expected<std::unique_ptr<DdsContext>> DdsContext::Create(const DdsOptions& options,
                                                         dds::DomainParticipantListener* listener) {
  if (auto s = options.validate(); !s) return s.error();
  dds::DomainParticipantQos pqos = dds::PARTICIPANT_QOS_DEFAULT;
  std::string profile_file = options.profile_file;
  if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE"); profile_file.empty() && env != nullptr)
    profile_file = env;
  if (!profile_file.empty()) {
    auto q = ProfileQos(profile_file, options.profile_name);
    if (!q) return q.error();
    pqos = std::move(*q);
    if (pqos.name() == dds::DomainParticipantQos().name()) pqos.name(options.participant_name);  // unnamed in the file
  } else {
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
  }
  if (auto s = ApplySecurity(options.security, pqos); !s) return s.error();
  std::unique_ptr<DdsContext> ctx(new DdsContext());
  // No status callbacks: the participant listener is there for discovery only,
  // and must not take data or liveliness events from the readers' own listeners.
  ctx->participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(
      options.domain_id, pqos, listener, dds::StatusMask::none());
  if (ctx->participant_ == nullptr)
    return MakeError(ErrorKind::kEnvironment,
                     "cannot create a DDS participant on domain " + std::to_string(options.domain_id) +
                         (profile_file.empty() ? "" : " with the profiles of " + profile_file) +
                         (options.security.dir.empty()
                              ? ""
                              : " with DDS Security identity '" + options.security.name + "' from " +
                                    options.security.dir +
                                    ": Fast DDS refused a certificate, the key or a signed document (check them "
                                    "with `openssl verify -CAfile identity_ca.pem " +
                                    options.security.name +
                                    ".cert.pem` and `openssl smime -verify -CAfile permissions_ca.pem -in "
                                    "governance.p7s` and permissions.p7s)"));
  ctx->secured_ = !options.security.dir.empty();
  if (auto p = ctx->publisherIn(""); !p) return p.error();
  if (auto sub = ctx->subscriberIn(""); !sub) return sub.error();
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

Expected<dds::Publisher*> DdsContext::publisherIn(const std::string& partition) {
  if (auto it = publishers_.find(partition); it != publishers_.end()) return it->second;
  dds::PublisherQos q = dds::PUBLISHER_QOS_DEFAULT;
  if (!partition.empty()) q.partition().push_back(partition.c_str());
  dds::Publisher* p = participant_->create_publisher(q);
  if (p == nullptr) return MakeError(ErrorKind::kEnvironment, "cannot create a DDS publisher in partition '" + partition + "'");
  publishers_.emplace(partition, p);
  return p;
}

Expected<dds::Subscriber*> DdsContext::subscriberIn(const std::string& partition) {
  if (auto it = subscribers_.find(partition); it != subscribers_.end()) return it->second;
  dds::SubscriberQos q = dds::SUBSCRIBER_QOS_DEFAULT;
  if (!partition.empty()) q.partition().push_back(partition.c_str());
  dds::Subscriber* s = participant_->create_subscriber(q);
  if (s == nullptr)
    return MakeError(ErrorKind::kEnvironment, "cannot create a DDS subscriber in partition '" + partition + "'");
  subscribers_.emplace(partition, s);
  return s;
}

namespace {
// " in partition P" for an error message, and what a refusal under DDS Security means.
std::string PartitionNote(const std::string& partition, bool secured) {
  std::string s = partition.empty() ? "" : " in partition " + partition;
  if (secured)
    s += " (DDS Security: check that the identity's grant in the permissions document allows this topic" +
         std::string(partition.empty() ? "" : " in this partition") +
         "; a sensor identity may publish only under the sensor ids granted to it, SECURITY.md)";
  return s;
}
}  // namespace

Expected<dds::DataWriter*> DdsContext::createWriter(TopicKind kind, dds::TypeSupport type,
                                                    const std::string& partition, const std::string& user_data) {
  return createWriterOn(kind, TopicName(kind), type, partition, user_data);
}

Expected<dds::DataReader*> DdsContext::createReader(TopicKind kind, dds::TypeSupport type,
                                                    const std::string& partition) {
  return createReaderOn(kind, TopicName(kind), type, partition);
}

Expected<dds::DataWriter*> DdsContext::createWriterOn(TopicKind kind, const std::string& topic_name,
                                                      dds::TypeSupport type, const std::string& partition,
                                                      const std::string& user_data) {
  auto t = topic(topic_name, type);
  if (!t) return t.error();
  auto publisher = publisherIn(partition);
  if (!publisher) return publisher.error();
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  ApplyTopicQos(kind, Side::kWriter, q);
  // Set at creation, so that the first announcement carries it (a later change would
  // reach readers as a QoS change, after the writer's first samples may have).
  if (!user_data.empty())
    q.user_data() = std::vector<eprosima::fastrtps::rtps::octet>(user_data.begin(), user_data.end());
  ApplyWriterTimes(q);
  // Large samples (grid chunks) go out asynchronously so a write never blocks on fragmentation.
  q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  dds::DataWriter* w = (*publisher)->create_datawriter(*t, q);
  if (w == nullptr)
    return MakeError(ErrorKind::kEnvironment,
                     "cannot create DDS writer on " + topic_name + PartitionNote(partition, secured_));
  return w;
}

Expected<dds::DataReader*> DdsContext::createReaderOn(TopicKind kind, const std::string& topic_name,
                                                      dds::TypeSupport type, const std::string& partition) {
  auto t = topic(topic_name, type);
  if (!t) return t.error();
  auto subscriber = subscriberIn(partition);
  if (!subscriber) return subscriber.error();
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  ApplyTopicQos(kind, Side::kReader, q);
  dds::DataReader* r = (*subscriber)->create_datareader(*t, q);
  if (r == nullptr)
    return MakeError(ErrorKind::kEnvironment,
                     "cannot create DDS reader on " + topic_name + PartitionNote(partition, secured_));
  return r;
}

Expected<dds::DataReader*> DdsContext::createFilteredReader(TopicKind kind, dds::TypeSupport type,
                                                            const std::string& partition, const ContentFilter& filter) {
  const std::string topic_name = TopicName(kind);
  auto t = topic(topic_name, type);
  if (!t) return t.error();
  const std::string filtered_name = topic_name + "/" + filter.class_name;
  dds::ContentFilteredTopic* cft = participant_->create_contentfilteredtopic(
      filtered_name, *t, filter.expression, filter.parameters, filter.class_name.c_str());
  if (cft == nullptr)
    return MakeError(ErrorKind::kEnvironment, "cannot create the DDS content-filtered topic " + filtered_name +
                                                  " (filter class " + filter.class_name +
                                                  " not registered, or its expression or parameters refused)");
  auto subscriber = subscriberIn(partition);
  if (!subscriber) return subscriber.error();
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  ApplyTopicQos(kind, Side::kReader, q);
  dds::DataReader* r = (*subscriber)->create_datareader(cft, q);
  if (r == nullptr) {
    participant_->delete_contentfilteredtopic(cft);
    return MakeError(ErrorKind::kEnvironment,
                     "cannot create DDS reader on " + filtered_name + PartitionNote(partition, secured_));
  }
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
