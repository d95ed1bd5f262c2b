// libFuzzer target for what `tessera depth --source ros2` does with bytes from the
// network: CDR deserialisation of sensor_msgs/Image and sensor_msgs/CameraInfo
// (idl/Ros2Image.idl, Fast CDR as the DDS reader does), their conversions
// (dds/Ros2ImageCodec.h), then the depth path an accepted frame takes (DepthScanner,
// Kinect model: components/DepthFramePipeline.h). The first byte chooses the type (even:
// Image, odd: CameraInfo); the rest is the payload.
// Beyond "no crash, no sanitizer report" it checks the converters' promises: a refusal
// has a message; an accepted image has its declared size within kRos2ImageMaxSidePx,
// one value per pixel, data of exactly step x height bytes, 16UC1 values in metres
// (0 to 65.535) and a stamp >= 0; an accepted calibration has finite positive focal
// lengths and its principal point within the image, and its scanner either builds or
// says why.
//
// Seeds in tests/fuzz/corpus/ros2_image (written by make_ros2_image_corpus.cc).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "Ros2ImagePubSubTypes.h"
#include "components/DepthFramePipeline.h"
#include "dds/Ros2ImageCodec.h"
#include "tests/fuzz/FuzzCdr.h"

namespace {

void Require(bool condition) {
  if (!condition) std::abort();
}

void CheckImage(const sensor_msgs::msg::dds_::Image_& in) {
  const auto out = tessera::DepthImageFromRos2(in);
  if (!out) {
    Require(!out.error().message.empty());
    return;
  }
  const auto& im = out->image;
  Require(im.width >= 1 && im.height >= 1 && static_cast<uint32_t>(im.width) <= tessera::kRos2ImageMaxSidePx &&
          static_cast<uint32_t>(im.height) <= tessera::kRos2ImageMaxSidePx);
  Require(static_cast<uint32_t>(im.width) == in.width() && static_cast<uint32_t>(im.height) == in.height());
  Require(im.depth_m.size() == static_cast<size_t>(im.width) * static_cast<size_t>(im.height));
  Require(static_cast<uint64_t>(in.step()) * in.height() == in.data().size());
  Require(in.encoding() == "16UC1" || in.encoding() == "32FC1");
  if (in.encoding() == "16UC1")
    for (float d : im.depth_m) Require(d >= 0.0f && d <= 65.536f);
  Require(out->stamp_ns >= 0);
  Require(out->frame_id.size() <= tessera::kRos2ImageMaxFrameIdBytes);
  // The depth path, with a calibration of the image's own size (what the source pairs
  // it with), only for images the converter bounds keep small enough to scan quickly.
  const tessera::PinholeIntrinsics k{0.8 * im.width + 1.0, 0.8 * im.width + 1.0, im.width / 2.0, im.height / 2.0};
  auto scanner = tessera::DepthScanner::Create(im.width, im.height, k, tessera::DepthScanOptions{});
  if (!scanner) {
    Require(!scanner.error().message.empty());
    return;
  }
  tessera::DepthCounters c;
  const auto sample = tessera::DepthFrameToSample(*scanner, im, tessera::KinectModelOptions{}, {}, &c);
  if (!sample) {
    Require(!sample.error().message.empty());
    return;
  }
  Require(sample->model.beams().beam_count == scanner->geometry().beam_count);
  Require(c.beams_hit + c.beams_no_return + c.beams_no_data == static_cast<uint64_t>(scanner->geometry().beam_count));
}

void CheckCameraInfo(const sensor_msgs::msg::dds_::CameraInfo_& in) {
  const auto out = tessera::CameraInfoFromRos2(in);
  if (!out) {
    Require(!out.error().message.empty());
    return;
  }
  const auto& k = out->intrinsics;
  Require(std::isfinite(k.fx_px) && k.fx_px > 0.0 && std::isfinite(k.fy_px) && k.fy_px > 0.0);
  Require(k.cx_px >= 0.0 && k.cx_px <= out->width && k.cy_px >= 0.0 && k.cy_px <= out->height);
  Require(out->width >= 1 && out->height >= 1 && static_cast<uint32_t>(out->width) <= tessera::kRos2ImageMaxSidePx &&
          static_cast<uint32_t>(out->height) <= tessera::kRos2ImageMaxSidePx);
  Require(k.validate().ok());
  auto scanner = tessera::DepthScanner::Create(out->width, out->height, k, tessera::DepthScanOptions{});
  if (!scanner) Require(!scanner.error().message.empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2 || size > (1u << 20)) return 0;
  if (data[0] % 2 == 0) {
    sensor_msgs::msg::dds_::Image_ in;
    if (tessera::fuzz::FromCdr<sensor_msgs::msg::dds_::Image_PubSubType>(data + 1, size - 1, in)) CheckImage(in);
  } else {
    sensor_msgs::msg::dds_::CameraInfo_ in;
    if (tessera::fuzz::FromCdr<sensor_msgs::msg::dds_::CameraInfo_PubSubType>(data + 1, size - 1, in)) CheckCameraInfo(in);
  }
  return 0;
}
