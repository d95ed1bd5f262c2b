#pragma once
// The DDS side of the transform buffer: readers on rt/tf (dynamic links), rt/tf_static
// (static links, transient local: a late start still gets every mount) and, for
// robots that publish no tf, a nav_msgs/Odometry topic (the vehicle's dynamic link),
// each feeding a tf/TransformBuffer. No thread of its own: the caller attaches the
// readers' conditions to its WaitSet and calls drain() when one fires, so that
// transforms and readings are taken in one loop, in arrival order.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "core/Expected.h"
#include "dds/DdsContext.h"
#include "tf/TransformBuffer.h"

namespace tessera {

// Which topics feed the buffer.
enum class TransformTopics {
  kTf,        // rt/tf and rt/tf_static
  kOdometry,  // the odometry topic and rt/tf_static (the mount, when it is published)
};

struct Ros2TransformListenerOptions {
  TransformTopics topics = TransformTopics::kTf;
  std::string tf_topic = kRos2TfTopic;
  std::string tf_static_topic = kRos2TfStaticTopic;
  std::string odometry_topic = kRos2OdometryTopic;  // kOdometry only
  std::string log_prefix = "tessera";               // "tessera laser front", for the lines it prints
};

struct Ros2TransformListenerCounters {
  uint64_t messages = 0;           // TFMessage and Odometry samples taken
  uint64_t messages_malformed = 0; // payloads that could not be deserialized
  uint64_t transforms_taken = 0;
  uint64_t transforms_refused = 0; // by the codec's checks or the buffer (tf/TransformBuffer.h)
};

class Ros2TransformListener {
 public:
  // Creates the readers. Errors: a reader could not be created.
  static Expected<std::unique_ptr<Ros2TransformListener>> Create(DdsContext& ctx,
                                                                  const Ros2TransformListenerOptions& options,
                                                                  TransformBuffer& buffer);

  // Adds the readers' data-available conditions to `waitset`.
  void attach(dds::WaitSet& waitset);
  // Takes every sample waiting on the readers into the buffer. Refusals are counted
  // and reported on stderr, at most one line per second.
  void drain();

  Ros2TransformListenerCounters counters() const { return c_; }
  // When the newest transform was taken (steady clock); none before the first.
  std::optional<std::chrono::steady_clock::time_point> newestTakenAt() const { return newest_; }

 private:
  Ros2TransformListener(Ros2TransformListenerOptions options, TransformBuffer& buffer)
      : o_(std::move(options)), buffer_(buffer) {}
  void report(const std::string& what);

  Ros2TransformListenerOptions o_;
  TransformBuffer& buffer_;
  dds::DataReader* tf_reader_ = nullptr;      // rt/tf or the odometry topic
  dds::DataReader* static_reader_ = nullptr;  // rt/tf_static
  Ros2TransformListenerCounters c_;
  std::optional<std::chrono::steady_clock::time_point> newest_;
  std::chrono::steady_clock::time_point last_report_{};
};

}  // namespace tessera
