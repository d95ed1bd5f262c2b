#include "components/DepthSequence.h"

#include <filesystem>

namespace tessera {

namespace fs = std::filesystem;

Expected<DepthSequence> DepthSequence::OpenTum(const std::string& path, const std::string& calibration,
                                               double rate_hz) {
  const fs::path dir(path);
  if (!fs::is_directory(dir))
    return MakeError(ErrorKind::kInvalidArgument, "--source tum needs --path DIR (the dataset folder), got " + path);
  auto cam = ReadTumCameraYaml(calibration.empty() ? (dir / "camera.yaml").string() : calibration);
  if (!cam) return cam.error();
  auto assoc = ReadTumAssociations((dir / "associations.txt").string());
  if (!assoc) return assoc.error();
  if (assoc->empty()) return MakeError(ErrorKind::kInconsistent, (dir / "associations.txt").string() + ": no frames");
  DepthSequence p;
  for (const TumFrame& f : *assoc)
    p.frames.push_back(DepthFrameRef{(dir / f.depth_file).string(), f.depth_stamp_s, TumGroundPose(f)});
  const double span = p.frames.back().stamp_s - p.frames.front().stamp_s;
  p.lap_gap_s = p.frames.size() > 1 ? span / static_cast<double>(p.frames.size() - 1) : 1.0 / rate_hz;
  const double scale = cam->depth_scale;
  const ImageSize size = cam->size;
  p.load = [scale, size](const DepthFrameRef& f) { return ReadTumDepthPng(f.path, scale, size); };
  p.size = cam->size;
  p.intrinsics = cam->intrinsics;
  p.description = "TUM RGB-D " + path + " (" + std::to_string(p.frames.size()) + " frames)";
  return p;
}

Expected<DepthSequence> DepthSequence::OpenNyu(const std::string& path, const std::string& calibration,
                                               double rate_hz) {
  fs::path pgm(path);
  if (fs::is_directory(pgm)) pgm /= "NYU_depth.pgm";
  const fs::path cal_path =
      calibration.empty() ? pgm.parent_path() / "kinect_disparity_calibration.yaml" : fs::path(calibration);
  auto cal = ReadKinectCalibrationYaml(cal_path.string());
  if (!cal) return cal.error();
  DepthSequence p;
  p.frames.push_back(DepthFrameRef{pgm.string(), 0.0, Pose2{}});  // a fixed camera at the world origin
  p.lap_gap_s = 1.0 / rate_hz;
  const KinectDisparityCalibration disparity = cal->disparity;
  p.load = [disparity](const DepthFrameRef& f) { return ReadKinectRawDisparityPgm(f.path, disparity); };
  p.size = kKinectImageSize;
  p.intrinsics = cal->depth_intrinsics;
  p.description = "raw Kinect disparity " + pgm.string();
  return p;
}

}  // namespace tessera
