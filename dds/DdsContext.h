#pragma once
// RAII over Fast DDS entities. Every process gets its participant here; QoS for
// every Tessera topic comes from one place (TopicQos below), never from XML, so a
// profile file given with --profile sets transports and discovery only.
#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/Expected.h"

namespace tessera {

namespace dds = eprosima::fastdds::dds;

// Topic names (docs/design.md, "The topics").
inline constexpr const char* kSensorModelTopic = "tessera/sensor_model";
inline constexpr const char* kGridTopic = "tessera/grid";
inline constexpr const char* kFusionStatusTopic = "tessera/fusion_status";
inline constexpr const char* kSensorStatusTopic = "tessera/sensor_status";
inline constexpr const char* kRos2MapTopic = "rt/map";                 // ROS 2 /map
inline constexpr const char* kRos2MapUpdatesTopic = "rt/map_updates";  // ROS 2 /map_updates
inline constexpr const char* kMapUpdateTopic = "tessera/map_update";  // world map deltas for the gateway

enum class TopicKind {
  kSensorModel,   // reliable, volatile, keep all (bounded: 16 per sensor): back-pressure, never overwritten
  kGrid,          // reliable, transient local, keep last 1 per chunk: late joiners get the whole map
  kFusionStatus,  // reliable, transient local, keep last 1
  kRos2Scan,      // ROS 2 sensor data: best effort (matches reliable and best-effort publishers), keep last 10
  kSensorStatus,   // reliable, transient local, keep last 1 per sensor (keyed by sensor_id)
  kRos2Map,        // nav_msgs/OccupancyGrid: reliable, transient local, keep last 1 (what ROS 2 map users expect)
  kRos2MapUpdates, // map_msgs/OccupancyGridUpdate: reliable, volatile, keep last 64 (a map's worth of blocks)
  kMapUpdate,      // world map deltas: reliable, transient local, keep last kMapUpdateHistoryDepth samples
  // ROS 2 inputs of live robots, with the QoS ROS 2 gives them (tf2_ros, sensor drivers):
  kRos2Tf,          // tf2_msgs/TFMessage: reliable, volatile, keep last 100
  kRos2TfStatic,    // tf2_msgs/TFMessage: reliable, transient local, keep last 1 (writer) / 100 (reader)
  kRos2Odometry,    // nav_msgs/Odometry: best effort reader (matches either publisher), keep last 50
  kRos2Image,       // sensor_msgs/Image: best effort reader, keep last 5
  kRos2CameraInfo,  // sensor_msgs/CameraInfo: best effort reader, keep last 5
  kSourceStatus,    // tessera/source_status: reliable, transient local, keep last 1 per sensor
};

inline constexpr const char* kRos2ScanTopic = "rt/scan";
inline constexpr const char* kRos2TfTopic = "rt/tf";                // ROS 2 /tf
inline constexpr const char* kRos2TfStaticTopic = "rt/tf_static";  // ROS 2 /tf_static
inline constexpr const char* kRos2OdometryTopic = "rt/odom";       // ROS 2 /odom
inline constexpr const char* kRos2DepthImageTopic = "rt/camera/depth/image_raw";
inline constexpr const char* kRos2DepthCameraInfoTopic = "rt/camera/depth/camera_info";
inline constexpr const char* kSourceStatusTopic = "tessera/source_status";

// tessera/map_update history kept by the writer (and asked by readers): about 4 min
// of samples at fusion's default 4 Hz publication (one sample per publication of up
// to 64 chunks), so a gateway restarted within that time gets every update it missed
// (docs/persistence.md). Memory: at most this many samples in fusion's writer.
inline constexpr int kMapUpdateHistoryDepth = 1024;

enum class TransportKind {
  kUdp,           // UDPv4 only (loopback and LAN; works across hosts and containers)
  kSharedMemory,  // Fast DDS builtins: shared memory on one host, UDP beyond
};

// DDS Security (SECURITY.md, docs/deploy.md): with a directory, the participant
// authenticates (builtin.PKI-DH), is access-controlled (builtin.Access-Permissions)
// and encrypts (builtin.AES-GCM-GMAC) with the files of the layout that
// deploy/security/make-test-ca.sh writes: identity_ca.pem, permissions_ca.pem,
// governance.p7s, permissions.p7s, NAME.cert.pem and NAME.key.pem, and
// identity_crl.pem if present (revoked identities). Security properties come from
// here only, never from a --profile file.
struct SecurityOptions {
  std::string dir;   // empty: no DDS Security (a plain participant)
  std::string name;  // the identity in dir (e.g. sensor, fusion, gateway)
  Status validate() const;
};

struct DdsOptions {
  int domain_id = 0;
  TransportKind transport = TransportKind::kUdp;
  int socket_buffer_bytes = 4 << 20;  // UDP loses large samples with the kernel defaults
  std::string participant_name = "tessera";
  // A Fast DDS XML profile file (deploy/profiles/): its participant profile sets the
  // transports and discovery, and then `transport` and `socket_buffer_bytes` above
  // are not used. Empty: the file named by FASTRTPS_DEFAULT_PROFILES_FILE, as any
  // Fast DDS program does; neither: the built-in transport above.
  std::string profile_file;
  // The participant profile in that file; empty: its is_default_profile="true" one.
  std::string profile_name;
  SecurityOptions security;
  Status validate() const;
};

class DdsContext {
 public:
  // `listener` (may be null) hears the participant's discovery from its creation on,
  // so it misses no peer; it must outlive the context.
  static Expected<std::unique_ptr<DdsContext>> Create(const DdsOptions& options,
                                                      dds::DomainParticipantListener* listener = nullptr);
  ~DdsContext();
  DdsContext(const DdsContext&) = delete;
  DdsContext& operator=(const DdsContext&) = delete;

  // The types are registered once per name; the writer/reader belong to this context.
  // `partition`: the DDS partition of the writer's publisher (the reader's
  // subscriber); empty: the default partition. Under DDS Security the grant must
  // allow it (sensor models: dds/SensorIdentity.h).
  // `user_data`: the writer's USER_DATA QoS, announced with it in discovery (a sensor
  // model writer's vehicle, core/VehicleName.h); empty: none.
  Expected<dds::DataWriter*> createWriter(TopicKind kind, dds::TypeSupport type, const std::string& partition = {},
                                          const std::string& user_data = {});
  Expected<dds::DataReader*> createReader(TopicKind kind, dds::TypeSupport type, const std::string& partition = {});
  // The same, on a topic name other than the kind's default (e.g. "rt/front/scan").
  Expected<dds::DataReader*> createReaderOn(TopicKind kind, const std::string& topic_name, dds::TypeSupport type,
                                            const std::string& partition = {});
  Expected<dds::DataWriter*> createWriterOn(TopicKind kind, const std::string& topic_name, dds::TypeSupport type,
                                            const std::string& partition = {}, const std::string& user_data = {});
  // A reader of the kind's topic through a ContentFilteredTopic: only the samples
  // the filter passes reach it (filtered at each writer that knows the filter class,
  // on receipt otherwise). The filter class must be registered on participant()
  // first (e.g. dds/ShardModelFilter.h). One filtered reader per kind and context.
  struct ContentFilter {
    std::string class_name;
    std::string expression;
    std::vector<std::string> parameters;
  };
  Expected<dds::DataReader*> createFilteredReader(TopicKind kind, dds::TypeSupport type, const std::string& partition,
                                                  const ContentFilter& filter);
  dds::DomainParticipant* participant() { return participant_; }
  // Whether the participant runs DDS Security (SecurityOptions::dir given).
  bool secured() const { return secured_; }

 private:
  DdsContext() = default;
  Expected<dds::Topic*> topic(const std::string& name, dds::TypeSupport& type);
  // The publisher (subscriber) of one partition, made on first use.
  Expected<dds::Publisher*> publisherIn(const std::string& partition);
  Expected<dds::Subscriber*> subscriberIn(const std::string& partition);
  dds::DomainParticipant* participant_ = nullptr;
  bool secured_ = false;
  std::map<std::string, dds::Publisher*> publishers_;    // by partition; "" is the default one
  std::map<std::string, dds::Subscriber*> subscribers_;
};

enum class TakeResult { kSample, kNone, kMalformed };

// take_next_sample, but a payload the generated code cannot deserialize (Fast CDR
// throws from inside take for a bad encapsulation or truncated data) is reported
// as kMalformed instead of unwinding through the caller: one bad packet from the
// network must not end the process. Samples without data (an instance disposed or
// left by its writers: a process that went away, a chunk fusion retired) are taken
// and skipped: ending the caller's loop there would leave the samples behind them
// unread until more data wakes the reader.
template <class T>
TakeResult TakeNext(dds::DataReader* reader, T& sample, dds::SampleInfo& info) {
  try {
    for (;;) {
      if (reader->take_next_sample(&sample, &info) != ReturnCode_t::RETCODE_OK) return TakeResult::kNone;
      if (info.valid_data) return TakeResult::kSample;
    }
  } catch (const std::exception&) {
    return TakeResult::kMalformed;
  }
}

// Blocks until `writer` has matched at least `count` readers or the timeout passes.
bool WaitForMatch(dds::DataWriter* writer, int count, double timeout_s);

}  // namespace tessera
