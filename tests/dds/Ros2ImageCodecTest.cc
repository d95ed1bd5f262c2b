#include "dds/Ros2ImageCodec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace tessera {
namespace {

using sensor_msgs::msg::dds_::CameraInfo_;
using sensor_msgs::msg::dds_::Image_;

// A 16UC1 image, little-endian, rows padded to `step` bytes with 0xAB.
Image_ Image16(uint32_t width, uint32_t height, const std::vector<uint16_t>& mm, uint32_t step) {
  Image_ m;
  m.width(width);
  m.height(height);
  m.encoding("16UC1");
  m.is_bigendian(0);
  m.step(step);
  m.data().assign(static_cast<size_t>(step) * height, 0xAB);
  for (uint32_t v = 0; v < height; ++v)
    for (uint32_t u = 0; u < width; ++u) {
      const uint16_t x = mm[v * width + u];
      m.data()[v * step + 2 * u] = static_cast<uint8_t>(x & 0xFF);
      m.data()[v * step + 2 * u + 1] = static_cast<uint8_t>(x >> 8);
    }
  m.header().stamp().sec(7);
  m.header().stamp().nanosec(250000000u);
  m.header().frame_id("/camera_depth_optical_frame");
  return m;
}

// A 32FC1 image in the given byte order, no padding.
Image_ Image32(uint32_t width, uint32_t height, const std::vector<float>& m_values, bool big_endian) {
  Image_ m;
  m.width(width);
  m.height(height);
  m.encoding("32FC1");
  m.is_bigendian(big_endian ? 1 : 0);
  m.step(width * 4);
  m.data().resize(static_cast<size_t>(width) * height * 4);
  for (size_t i = 0; i < m_values.size(); ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &m_values[i], 4);
    for (int b = 0; b < 4; ++b) {
      const int shift = big_endian ? 8 * (3 - b) : 8 * b;
      m.data()[4 * i + static_cast<size_t>(b)] = static_cast<uint8_t>(bits >> shift);
    }
  }
  m.header().frame_id("cam");
  return m;
}

CameraInfo_ Info(uint32_t width, uint32_t height) {
  CameraInfo_ c;
  c.width(width);
  c.height(height);
  c.k({525.0, 0.0, 319.5, 0.0, 526.0, 239.5, 0.0, 0.0, 1.0});
  c.header().frame_id("/camera_depth_optical_frame");
  c.header().stamp().sec(3);
  return c;
}

TEST(Ros2ImageCodec, Converts16UC1MillimetresWithRowPadding) {
  // 3x2, step 8 (6 bytes of pixels + 2 of padding per row).
  const auto m = Image16(3, 2, {1000, 0, 65535, 1, 2500, 4000}, 8);
  auto out = DepthImageFromRos2(m);
  ASSERT_TRUE(out.ok()) << out.error().ToString();
  EXPECT_EQ(out->image.width, 3);
  EXPECT_EQ(out->image.height, 2);
  ASSERT_EQ(out->image.depth_m.size(), 6u);
  EXPECT_FLOAT_EQ(out->image.at(0, 0), 1.0f);
  EXPECT_EQ(out->image.at(1, 0), 0.0f);  // no data stays no data
  EXPECT_FLOAT_EQ(out->image.at(2, 0), 65.535f);
  EXPECT_FLOAT_EQ(out->image.at(0, 1), 0.001f);
  EXPECT_FLOAT_EQ(out->image.at(1, 1), 2.5f);
  EXPECT_FLOAT_EQ(out->image.at(2, 1), 4.0f);
  EXPECT_EQ(out->stamp_ns, 7250000000);
  EXPECT_EQ(out->frame_id, "camera_depth_optical_frame");  // the leading '/' dropped, as tf2 does
}

TEST(Ros2ImageCodec, Converts16UC1BigEndian) {
  auto m = Image16(1, 1, {0}, 2);
  m.is_bigendian(1);
  m.data() = {0x04, 0xD2};  // 1234 mm
  auto out = DepthImageFromRos2(m);
  ASSERT_TRUE(out.ok()) << out.error().ToString();
  EXPECT_FLOAT_EQ(out->image.at(0, 0), 1.234f);
}

TEST(Ros2ImageCodec, Converts32FC1MetresInEitherByteOrderKeepingNoData) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::vector<float> values{2.25f, nan, inf, 0.0f};
  for (bool big : {false, true}) {
    auto out = DepthImageFromRos2(Image32(2, 2, values, big));
    ASSERT_TRUE(out.ok()) << out.error().ToString();
    EXPECT_EQ(out->image.at(0, 0), 2.25f);
    EXPECT_TRUE(std::isnan(out->image.at(1, 0)));
    EXPECT_EQ(out->image.at(0, 1), inf);
    EXPECT_EQ(out->image.at(1, 1), 0.0f);
    EXPECT_EQ(out->frame_id, "cam");
    EXPECT_EQ(out->stamp_ns, 0);
  }
}

TEST(Ros2ImageCodec, RefusesOtherEncodingsNamingThem) {
  auto m = Image16(2, 2, {1, 2, 3, 4}, 4);
  for (const char* enc : {"rgb8", "mono16", "16SC1", "", "32fc1"}) {
    m.encoding(enc);
    auto out = DepthImageFromRos2(m);
    ASSERT_FALSE(out.ok()) << enc;
    EXPECT_NE(out.error().message.find(std::string("\"") + enc + "\""), std::string::npos) << out.error().message;
  }
}

TEST(Ros2ImageCodec, RefusesStepTimesHeightDisagreeingWithData) {
  auto m = Image16(3, 2, {1, 2, 3, 4, 5, 6}, 6);
  m.data().pop_back();  // truncated
  auto out = DepthImageFromRos2(m);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(out.error().message.find("step x height = 6 x 2 = 12 bytes, but data holds 11"), std::string::npos)
      << out.error().message;
  m.data().resize(13);  // too long
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
  m.data().resize(12);
  EXPECT_TRUE(DepthImageFromRos2(m).ok());
}

TEST(Ros2ImageCodec, RefusesAStepShorterThanARow) {
  auto m = Image16(3, 2, {1, 2, 3, 4, 5, 6}, 6);
  m.step(5);
  m.data().resize(10);  // step x height agrees: the row is still too short
  auto out = DepthImageFromRos2(m);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.error().message.find("shorter than a row"), std::string::npos) << out.error().message;
}

TEST(Ros2ImageCodec, RefusesEmptyAndOversizedImages) {
  auto m = Image16(2, 2, {1, 2, 3, 4}, 4);
  m.width(0);
  m.step(0);
  m.data().clear();
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
  m.width(kRos2ImageMaxSidePx + 1);
  m.height(1);
  m.step(2 * (kRos2ImageMaxSidePx + 1));
  m.data().assign(m.step(), 0);
  auto out = DepthImageFromRos2(m);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().kind, ErrorKind::kOutOfRange);
  // A huge step with height 1 and no data: refused on the size check, no allocation.
  m.width(2);
  m.step(0xFFFFFFFFu);
  m.height(kRos2ImageMaxSidePx);
  m.data().clear();
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
}

TEST(Ros2ImageCodec, RefusesBadByteOrderStampAndFrameId) {
  auto m = Image16(1, 1, {5}, 2);
  m.is_bigendian(2);
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
  m.is_bigendian(0);
  m.header().stamp().sec(-1);
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
  m.header().stamp().sec(1);
  m.header().stamp().nanosec(1000000000u);
  auto out = DepthImageFromRos2(m);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.error().message.find("not a time"), std::string::npos);
  m.header().stamp().nanosec(999999999u);
  EXPECT_TRUE(DepthImageFromRos2(m).ok());
  m.header().frame_id(std::string(kRos2ImageMaxFrameIdBytes + 1, 'f'));
  EXPECT_FALSE(DepthImageFromRos2(m).ok());
}

TEST(Ros2ImageCodec, CameraInfoGivesIntrinsicsFromK) {
  auto out = CameraInfoFromRos2(Info(640, 480));
  ASSERT_TRUE(out.ok()) << out.error().ToString();
  EXPECT_EQ(out->width, 640);
  EXPECT_EQ(out->height, 480);
  EXPECT_EQ(out->intrinsics.fx_px, 525.0);
  EXPECT_EQ(out->intrinsics.fy_px, 526.0);
  EXPECT_EQ(out->intrinsics.cx_px, 319.5);
  EXPECT_EQ(out->intrinsics.cy_px, 239.5);
  EXPECT_EQ(out->frame_id, "camera_depth_optical_frame");
  EXPECT_EQ(out->stamp_ns, 3000000000);
  DepthImage same{640, 480, {}}, other{320, 240, {}};
  EXPECT_TRUE(CameraInfoMatches(*out, same));
  EXPECT_FALSE(CameraInfoMatches(*out, other));
}

TEST(Ros2ImageCodec, CameraInfoRefusesUncalibratedAndInconsistentIntrinsics) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    int index;
    double value;
  };
  for (const Case c : {Case{0, 0.0}, Case{0, -525.0}, Case{4, nan}, Case{0, HUGE_VAL}, Case{2, -1.0},
                       Case{2, 641.0}, Case{5, 481.0}, Case{5, nan}}) {
    auto info = Info(640, 480);
    info.k()[static_cast<size_t>(c.index)] = c.value;
    auto out = CameraInfoFromRos2(info);
    EXPECT_FALSE(out.ok()) << "k[" << c.index << "] = " << c.value;
  }
  auto info = Info(0, 480);
  EXPECT_FALSE(CameraInfoFromRos2(info).ok());
  info = Info(640, kRos2ImageMaxSidePx + 1);
  EXPECT_FALSE(CameraInfoFromRos2(info).ok());
  info = Info(640, 480);
  info.header().stamp().nanosec(1000000000u);
  EXPECT_FALSE(CameraInfoFromRos2(info).ok());
}

}  // namespace
}  // namespace tessera
