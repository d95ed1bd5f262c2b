#include "components/DepthFramePipeline.h"

namespace tessera {

Expected<SensorModelSample> DepthFrameToSample(const DepthScanner& scanner, const DepthImage& image,
                                               const KinectModelOptions& model_options, const DepthFramePose& pose,
                                               DepthCounters* counters) {
  DepthScanStats ss;
  auto scan = scanner.scan(image, &ss);
  if (!scan) return scan.error();
  scan->stamp_s = pose.stamp_s;
  scan->T_world_vehicle = pose.T_world_vehicle;
  scan->T_vehicle_sensor = pose.T_vehicle_sensor;
  KinectModelStats ms;
  auto model = BuildKinectModel(*scan, model_options, &ms);
  // The scan's counts describe the image whether or not a model follows.
  if (counters) {
    counters->beams_hit += static_cast<uint64_t>(ss.beams_hit);
    counters->beams_no_return += static_cast<uint64_t>(ss.beams_no_return);
    counters->beams_no_data += static_cast<uint64_t>(ss.beams_no_data);
    counters->pixels_no_data += static_cast<uint64_t>(ss.pixels_no_data);
    counters->pixels_below_min += static_cast<uint64_t>(ss.pixels_below_min);
    counters->pixels_beyond_max += static_cast<uint64_t>(ss.pixels_beyond_max);
  }
  if (!model) return model.error();
  if (counters) counters->cells_protected += static_cast<uint64_t>(ms.cells_protected);
  SensorModelSample s;
  s.stamp_ns = pose.stamp_ns;
  s.T_vehicle_sensor = scan->T_vehicle_sensor;
  s.T_world_vehicle = scan->T_world_vehicle;
  s.model = std::move(*model);
  return s;
}

}  // namespace tessera
