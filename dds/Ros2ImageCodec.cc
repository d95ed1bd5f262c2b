#include "dds/Ros2ImageCodec.h"

#include <cmath>
#include <cstring>

namespace tessera {
namespace {

Error Bad(const char* type, ErrorKind k, const std::string& m) { return MakeError(k, std::string(type) + ": " + m); }

// builtin_interfaces/Time -> ns; none for a value that is not a time.
Expected<int64_t> StampNs(const char* type, const builtin_interfaces::msg::dds_::Time_& t) {
  if (t.sec() < 0 || t.nanosec() >= 1000000000u)
    return Bad(type, ErrorKind::kOutOfRange,
               "header stamp " + std::to_string(t.sec()) + " s + " + std::to_string(t.nanosec()) +
                   " ns is not a time (sec >= 0, nanosec < 1e9)");
  return static_cast<int64_t>(t.sec()) * 1000000000 + static_cast<int64_t>(t.nanosec());
}

Expected<std::string> FrameId(const char* type, const std::string& in) {
  if (in.size() > kRos2ImageMaxFrameIdBytes)
    return Bad(type, ErrorKind::kOutOfRange,
               "frame_id of " + std::to_string(in.size()) + " bytes (at most " +
                   std::to_string(kRos2ImageMaxFrameIdBytes) + ")");
  return (!in.empty() && in.front() == '/') ? in.substr(1) : in;
}

Status CheckSize(const char* type, uint32_t width, uint32_t height) {
  if (width == 0 || height == 0 || width > kRos2ImageMaxSidePx || height > kRos2ImageMaxSidePx)
    return Bad(type, ErrorKind::kOutOfRange,
               std::to_string(width) + "x" + std::to_string(height) + " pixels (each side must be 1.." +
                   std::to_string(kRos2ImageMaxSidePx) + ")");
  return OkStatus();
}

bool HostIsBigEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

// `n` bytes at p, in the order the message gives, as the host's value.
template <class T>
T Read(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap)
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace

Expected<Ros2DepthImage> DepthImageFromRos2(const sensor_msgs::msg::dds_::Image_& in) {
  const char* type = "Image";
  const std::string& enc = in.encoding();
  const bool mm16 = enc == "16UC1";
  if (!mm16 && enc != "32FC1")
    // Quoted as sent (the caller escapes it for the log): a colour or disparity image is
    // no depth the models read.
    return Bad(type, ErrorKind::kInvalidArgument,
               "encoding \"" + enc.substr(0, 64) + "\" is not a depth encoding (16UC1 in mm or 32FC1 in m)");
  if (auto s = CheckSize(type, in.width(), in.height()); !s) return s.error();
  if (in.is_bigendian() > 1)
    return Bad(type, ErrorKind::kInvalidArgument,
               "is_bigendian is " + std::to_string(in.is_bigendian()) + " (0 or 1)");
  const uint64_t bpp = mm16 ? 2 : 4;
  const uint64_t w = in.width(), h = in.height(), step = in.step();
  if (step < w * bpp)
    return Bad(type, ErrorKind::kInconsistent,
               "step of " + std::to_string(step) + " bytes is shorter than a row of " + std::to_string(w) + " " + enc +
                   " pixels (" + std::to_string(w * bpp) + " bytes)");
  if (step * h != in.data().size())
    return Bad(type, ErrorKind::kInconsistent,
               "step x height = " + std::to_string(step) + " x " + std::to_string(h) + " = " +
                   std::to_string(step * h) + " bytes, but data holds " + std::to_string(in.data().size()));
  auto stamp = StampNs(type, in.header().stamp());
  if (!stamp) return stamp.error();
  auto frame = FrameId(type, in.header().frame_id());
  if (!frame) return frame.error();

  Ros2DepthImage out;
  out.stamp_ns = *stamp;
  out.frame_id = std::move(*frame);
  out.image.width = static_cast<int>(w);
  out.image.height = static_cast<int>(h);
  out.image.depth_m.resize(static_cast<size_t>(w * h));
  const bool swap = (in.is_bigendian() == 1) != HostIsBigEndian();
  const uint8_t* data = in.data().data();
  float* dst = out.image.depth_m.data();
  for (uint64_t v = 0; v < h; ++v) {
    const uint8_t* row = data + v * step;
    for (uint64_t u = 0; u < w; ++u, ++dst) {
      if (mm16) {
        // 0 stays 0: "no data" for the depth path.
        *dst = static_cast<float>(Read<uint16_t>(row + u * 2, swap)) * 0.001f;
      } else {
        *dst = Read<float>(row + u * 4, swap);
      }
    }
  }
  return out;
}

Expected<Ros2CameraInfo> CameraInfoFromRos2(const sensor_msgs::msg::dds_::CameraInfo_& in) {
  const char* type = "CameraInfo";
  if (auto s = CheckSize(type, in.width(), in.height()); !s) return s.error();
  const auto& k = in.k();
  const double fx = k[0], cx = k[2], fy = k[4], cy = k[5];
  if (!(std::isfinite(fx) && fx > 0.0 && std::isfinite(fy) && fy > 0.0))
    return Bad(type, ErrorKind::kInvalidArgument,
               "focal lengths k[0] = " + std::to_string(fx) + ", k[4] = " + std::to_string(fy) +
                   " px must be finite and > 0 (an uncalibrated camera publishes zeros)");
  const double w = in.width(), h = in.height();
  if (!(std::isfinite(cx) && cx >= 0.0 && cx <= w && std::isfinite(cy) && cy >= 0.0 && cy <= h))
    return Bad(type, ErrorKind::kOutOfRange,
               "principal point (k[2], k[5]) = (" + std::to_string(cx) + ", " + std::to_string(cy) +
                   ") px lies outside the " + std::to_string(in.width()) + "x" + std::to_string(in.height()) +
                   " image");
  auto stamp = StampNs(type, in.header().stamp());
  if (!stamp) return stamp.error();
  auto frame = FrameId(type, in.header().frame_id());
  if (!frame) return frame.error();
  Ros2CameraInfo out;
  out.width = static_cast<int>(in.width());
  out.height = static_cast<int>(in.height());
  out.intrinsics = {fx, fy, cx, cy};
  out.frame_id = std::move(*frame);
  out.stamp_ns = *stamp;
  return out;
}

bool CameraInfoMatches(const Ros2CameraInfo& info, const DepthImage& image) {
  return info.width == image.width && info.height == image.height;
}

}  // namespace tessera
