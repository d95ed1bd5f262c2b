#include "dds/Ros2ScanSource.h"

#include <cstdio>

#include "Ros2LaserScanPubSubTypes.h"
#include "core/LogEscape.h"
#include "dds/Ros2ScanCodec.h"

namespace tessera {

Status RunRos2ScanSource(DdsContext& ctx, const Ros2ScanSourceOptions& o, LaserPipeline& pub, std::stop_token stop) {
  auto reader = ctx.createReaderOn(TopicKind::kRos2Scan, o.topic,
                                   dds::TypeSupport(new sensor_msgs::msg::dds_::LaserScan_PubSubType()));
  if (!reader) return reader.error();
  const char* id = pub.sensorId().c_str();
  std::fprintf(stderr, "tessera laser %s: subscribed to ROS 2 LaserScan on %s\n", id, o.topic.c_str());
  dds::GuardCondition wake;
  const std::stop_callback on_stop(stop, [&wake] { wake.set_trigger_value(true); });
  dds::WaitSet ws;
  (*reader)->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  ws.attach_condition((*reader)->get_statuscondition());
  ws.attach_condition(wake);
  sensor_msgs::msg::dds_::LaserScan_ in;
  uint64_t rejected = 0;
  while (!stop.stop_requested() && (o.max_scans == 0 || static_cast<int64_t>(pub.published()) < o.max_scans)) {
    dds::ConditionSeq active;
    ws.wait(active, eprosima::fastrtps::Duration_t(1, 0));
    dds::SampleInfo info;
    for (TakeResult t; (t = TakeNext(*reader, in, info)) != TakeResult::kNone;) {
      auto scan = t == TakeResult::kSample
                      ? LaserScanFromRos2(in)
                      : Expected<LaserScan>(MakeError(ErrorKind::kParse, "payload could not be deserialized"));
      if (!scan) {
        ++rejected;
        // The error is built from what a remote writer sent: escaped, it stays one line.
        std::fprintf(stderr, "tessera laser %s: LaserScan rejected (%llu so far): %s\n", id,
                     static_cast<unsigned long long>(rejected), EscapeForLog(scan.error().ToString()).c_str());
        continue;
      }
      scan->T_world_vehicle = o.T_world_vehicle;
      scan->T_vehicle_sensor = o.T_vehicle_sensor;
      pub.publish(*scan);
    }
  }
  return OkStatus();
}

}  // namespace tessera
