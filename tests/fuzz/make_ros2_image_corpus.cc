// Writes the seed files of tests/fuzz/corpus/ros2_image/ (a type byte, 0 Image or 1
// CameraInfo, then the CDR-serialized sample as a ROS 2 depth driver publishes it: a
// 16UC1 frame with padded rows and no-data pixels, a big-endian 32FC1 frame with NaN
// and infinities, a colour frame (refused), their calibrations). Not part of the build;
// link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen tests/fuzz/make_ros2_image_corpus.cc \
//     build/idl/libtessera_idl.a -lfastrtps -lfastcdr -o /tmp/make_ros2_image_corpus
//   /tmp/make_ros2_image_corpus tests/fuzz/corpus/ros2_image
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include "Ros2ImagePubSubTypes.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

using sensor_msgs::msg::dds_::CameraInfo_;
using sensor_msgs::msg::dds_::Image_;

template <class PubSubType, class Message>
bool Write(const std::string& path, char type_byte, Message& m) {
  return tessera::fuzz::WriteCdr<PubSubType>(path, m, std::string(1, type_byte));
}

Image_ Frame(const char* encoding, uint32_t width, uint32_t height, uint32_t bytes_per_pixel, uint32_t padding) {
  Image_ m;
  m.header().stamp().sec(1'700'000'000);
  m.header().stamp().nanosec(500'000'000);
  m.header().frame_id("camera_depth_optical_frame");
  m.width(width);
  m.height(height);
  m.encoding(encoding);
  m.step(width * bytes_per_pixel + padding);
  m.data().assign(static_cast<size_t>(m.step()) * height, 0);
  return m;
}

CameraInfo_ Calibration(uint32_t width, uint32_t height) {
  CameraInfo_ c;
  c.header().frame_id("camera_depth_optical_frame");
  c.width(width);
  c.height(height);
  c.distortion_model("plumb_bob");
  c.d({0.0, 0.0, 0.0, 0.0, 0.0});
  const double f = 0.9 * width;
  c.k({f, 0.0, (width - 1) / 2.0, 0.0, f, (height - 1) / 2.0, 0.0, 0.0, 1.0});
  c.r({1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0});
  c.p({f, 0.0, (width - 1) / 2.0, 0.0, 0.0, f, (height - 1) / 2.0, 0.0, 0.0, 0.0, 1.0, 0.0});
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  using ImageType = sensor_msgs::msg::dds_::Image_PubSubType;
  using InfoType = sensor_msgs::msg::dds_::CameraInfo_PubSubType;
  // 16UC1, 40x30, rows padded by 4 bytes; a wall at 1.5 m with a hole of no data.
  Image_ mm = Frame("16UC1", 40, 30, 2, 4);
  for (uint32_t v = 0; v < 30; ++v)
    for (uint32_t u = 0; u < 40; ++u) {
      const uint16_t d = (u > 10 && u < 15) ? 0 : 1500;
      mm.data()[v * mm.step() + 2 * u] = static_cast<uint8_t>(d & 0xFF);
      mm.data()[v * mm.step() + 2 * u + 1] = static_cast<uint8_t>(d >> 8);
    }
  bool ok = Write<ImageType>(dir + "/image_16uc1_40x30", 0, mm);
  // 32FC1 big-endian, 24x16: 2.5 m, with NaN and +inf pixels.
  Image_ m = Frame("32FC1", 24, 16, 4, 0);
  m.is_bigendian(1);
  for (uint32_t i = 0; i < 24 * 16; ++i) {
    const float d = i % 7 == 0 ? std::numeric_limits<float>::quiet_NaN()
                               : (i % 11 == 0 ? std::numeric_limits<float>::infinity() : 2.5f);
    uint32_t bits = 0;
    std::memcpy(&bits, &d, 4);
    for (int b = 0; b < 4; ++b) m.data()[4 * i + static_cast<uint32_t>(b)] = static_cast<uint8_t>(bits >> (8 * (3 - b)));
  }
  ok &= Write<ImageType>(dir + "/image_32fc1_be_24x16", 2, m);
  Image_ colour = Frame("rgb8", 8, 4, 3, 0);
  ok &= Write<ImageType>(dir + "/image_rgb8_refused", 4, colour);
  CameraInfo_ c40 = Calibration(40, 30);
  ok &= Write<InfoType>(dir + "/camera_info_40x30", 1, c40);
  CameraInfo_ c640 = Calibration(640, 480);
  ok &= Write<InfoType>(dir + "/camera_info_640x480", 3, c640);
  return ok ? 0 : 1;
}
