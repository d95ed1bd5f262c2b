#pragma once
// `tessera laser --source ros2`: every sensor_msgs/LaserScan on a ROS 2 topic becomes
// one model, posed at its own header stamp in its own header frame (dds/Ros2Poser.h:
// the transform tree, odometry, or fixed poses). A scan waits up to the pose wait for
// the transforms of its stamp; one that finds none is counted and never published at
// a wrong pose.
#include <cstdint>
#include <stop_token>
#include <string>

#include "components/LaserPipeline.h"
#include "core/Expected.h"
#include "dds/DdsContext.h"
#include "dds/Ros2Poser.h"

namespace tessera {

class SourceStatusPublisher;

struct Ros2ScanSourceOptions {
  std::string topic = kRos2ScanTopic;  // ROS 2 /scan is rt/scan
  Ros2PoseOptions pose;
  int64_t max_scans = 0;  // published scans; 0: no limit
  Status validate() const;
};

struct Ros2ScanCounters {
  uint64_t received = 0;   // samples taken off the topic
  uint64_t rejected = 0;   // malformed or invalid LaserScan (dds/Ros2ScanCodec.h)
  PoseCounters pose;       // no_transform, tilted, late
  Ros2TransformListenerCounters transforms;  // what the transform topics brought
};

// Runs until a stop or max_scans. `status`, when given, gets the counters written at
// most once a second and at the end (tessera/source_status). Errors: invalid options,
// a reader that could not be created.
Expected<Ros2ScanCounters> RunRos2ScanSource(DdsContext& ctx, const Ros2ScanSourceOptions& options,
                                             LaserPipeline& pipeline, SourceStatusPublisher* status,
                                             std::stop_token stop);

}  // namespace tessera
