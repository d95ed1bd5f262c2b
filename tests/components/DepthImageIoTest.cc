// Depth files (components/DepthImageIo.h): the real TUM and NYU frames of shared/data
// (skipped without them), then bad files.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "components/DepthImageIo.h"
#include "components/DepthScan.h"
#include "components/KinectModel.h"
#include "components/TelemetricModel.h"
#include "core/LogOdds.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) { return (fs::path(::testing::TempDir()) / ("tessera_depth_" + name)).string(); }

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

std::vector<uint8_t> Pgm(const std::string& header, const std::vector<uint16_t>& samples) {
  std::vector<uint8_t> b(header.begin(), header.end());
  for (uint16_t s : samples) {
    b.push_back(static_cast<uint8_t>(s & 0xff));
    b.push_back(static_cast<uint8_t>(s >> 8));
  }
  return b;
}

// ---------------------------------------------------------------- real data

const std::string kData = TESSERA_DATA_DIR;
const std::string kTumDir = kData + "/tum-rgbd-fr1-rpy";
const std::string kNyuDir = kData + "/nyu-depth-v2-raw-kinect";

TEST(TumData, CameraAndAssociations) {
  if (!fs::exists(kTumDir)) GTEST_SKIP() << "needs " << kTumDir;
  auto cam = ReadTumCameraYaml(kTumDir + "/camera.yaml");
  ASSERT_TRUE(cam.ok()) << cam.error().ToString();
  EXPECT_DOUBLE_EQ(cam->intrinsics.fx_px, 517.306408);  // the calibrated set, not ros_default's 525
  EXPECT_DOUBLE_EQ(cam->intrinsics.fy_px, 516.469215);
  EXPECT_DOUBLE_EQ(cam->intrinsics.cx_px, 318.643040);
  EXPECT_DOUBLE_EQ(cam->intrinsics.cy_px, 255.313989);
  EXPECT_EQ(cam->size.width, 640);
  EXPECT_EQ(cam->size.height, 480);
  EXPECT_DOUBLE_EQ(cam->depth_scale, 5000.0);
  auto frames = ReadTumAssociations(kTumDir + "/associations.txt");
  ASSERT_TRUE(frames.ok()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 30u);
  EXPECT_EQ(frames->front().depth_file, "depth/1305031229.528784.png");
  EXPECT_DOUBLE_EQ(frames->front().tx_m, 1.2989);
  EXPECT_DOUBLE_EQ(frames->front().qw, -0.4784);
  // The camera turns in place (README: ~125° of yaw through ±180°): positions within
  // a few cm, headings all in the back half-plane (|yaw| > 90°).
  for (const TumFrame& f : *frames) {
    auto p = TumGroundPose(f);
    ASSERT_TRUE(p.ok()) << p.error().ToString();
    EXPECT_NEAR(p->x_m, frames->front().tx_m, 0.2);
    EXPECT_NEAR(p->y_m, frames->front().ty_m, 0.2);
    EXPECT_GT(std::abs(p->yaw_rad), M_PI / 2);
  }
}

TEST(TumData, AllFramesLoadAndScan) {
  if (!fs::exists(kTumDir)) GTEST_SKIP() << "needs " << kTumDir;
  auto cam = ReadTumCameraYaml(kTumDir + "/camera.yaml");
  auto frames = ReadTumAssociations(kTumDir + "/associations.txt");
  ASSERT_TRUE(cam.ok() && frames.ok());
  auto scanner = DepthScanner::Create(640, 480, cam->intrinsics, {});
  ASSERT_TRUE(scanner.ok());
  float lo = 1e9f, hi = 0.0f;
  for (const TumFrame& f : *frames) {
    auto im = ReadTumDepthPng(kTumDir + "/" + f.depth_file, cam->depth_scale, cam->size);
    ASSERT_TRUE(im.ok()) << im.error().ToString();
    ASSERT_EQ(im->width, 640);
    ASSERT_EQ(im->height, 480);
    int64_t valid = 0;
    for (float z : im->depth_m)
      if (z > 0.0f) ++valid, lo = std::min(lo, z), hi = std::max(hi, z);
    const double fraction = static_cast<double>(valid) / (640.0 * 480.0);
    // README: 70.6-79.1 % valid per frame.
    EXPECT_GE(fraction, 0.705) << f.depth_file;
    EXPECT_LE(fraction, 0.792) << f.depth_file;
    DepthScanStats st;
    auto scan = scanner->scan(*im, &st);
    ASSERT_TRUE(scan.ok());
    // An office seen from 1.5 m with the camera pitched 20-50° down: the principal row
    // sees desks, walls and floor, so most beams hit within 6 m; the rest are holes.
    EXPECT_GE(st.beams_hit, 500) << f.depth_file;  // the sequence gives 531..599 of 632
    KinectModelStats ms;
    auto model = BuildKinectModel(*scan, KinectModelOptions{}, &ms);
    ASSERT_TRUE(model.ok()) << model.error().ToString();
    EXPECT_EQ(ms.beams.beams_hit, st.beams_hit);
    EXPECT_EQ(ms.beams.beams_invalid, st.beams_no_data);
    std::printf("%s: valid %.1f %%, beams hit %d, no return %d, no data %d, cells protected %lld\n",
                f.depth_file.c_str(), 100.0 * fraction, st.beams_hit, st.beams_no_return, st.beams_no_data,
                static_cast<long long>(ms.cells_protected));
  }
  // README: valid depth 0.678-9.539 m over the 30 frames (1/5000 m steps).
  EXPECT_NEAR(lo, 0.678, 0.0005);
  EXPECT_NEAR(hi, 9.539, 0.0005);
}

TEST(NyuData, RawDisparityFrame) {
  const std::string pgm = kNyuDir + "/NYU_depth.pgm";
  if (!fs::exists(pgm)) GTEST_SKIP() << "needs " << pgm;
  auto cal = ReadKinectCalibrationYaml(kNyuDir + "/kinect_disparity_calibration.yaml");
  ASSERT_TRUE(cal.ok()) << cal.error().ToString();
  EXPECT_DOUBLE_EQ(cal->disparity.depth_param1, 351.3);
  EXPECT_DOUBLE_EQ(cal->disparity.depth_param2, 1092.5);
  EXPECT_EQ(cal->disparity.no_reading_value, 2047);
  EXPECT_DOUBLE_EQ(cal->depth_intrinsics.fx_px, 5.8262448167737955e+02);  // depth_camera, not rgb_camera
  EXPECT_DOUBLE_EQ(cal->depth_intrinsics.cy_px, 2.3844389626620386e+02);
  DisparityStats st;
  auto im = ReadKinectRawDisparityPgm(pgm, cal->disparity, &st);
  ASSERT_TRUE(im.ok()) << im.error().ToString();
  EXPECT_EQ(im->width, 640);
  EXPECT_EQ(im->height, 480);
  EXPECT_EQ(st.min_raw, 839);  // README §3
  EXPECT_EQ(st.max_raw, 1040);
  EXPECT_EQ(st.no_reading, 22199);
  EXPECT_EQ(st.out_of_domain, 0);
  float lo = 1e9f, hi = 0.0f;
  int64_t zeros = 0;
  for (float z : im->depth_m) {
    if (z == 0.0f) ++zeros;
    else lo = std::min(lo, z), hi = std::max(hi, z);
  }
  EXPECT_EQ(zeros, 22199);
  EXPECT_FLOAT_EQ(lo, static_cast<float>(351.3 / (1092.5 - 839)));   // 1.386 m
  EXPECT_FLOAT_EQ(hi, static_cast<float>(351.3 / (1092.5 - 1040)));  // 6.691 m
  // A scan of the basement; with max range 10 m every reading is a hit or no data.
  DepthScanOptions o;
  o.max_range_m = 10.0;
  DepthScanStats ss;
  auto scan = DepthImageToScan(*im, cal->depth_intrinsics, o, &ss);
  ASSERT_TRUE(scan.ok());
  EXPECT_EQ(ss.beams_no_return, 0);
  EXPECT_GE(ss.beams_hit, 632 * 9 / 10);
  for (float r : scan->ranges_m)
    if (std::isfinite(r)) {
      EXPECT_TRUE(r >= 1.38f && r <= 6.69f * 1.2f) << r;  // 1/cos(28.8°) = 1.14 at the edges
    }
  std::printf("NYU: beams hit %d, no data %d\n", ss.beams_hit, ss.beams_no_data);
}

// ---------------------------------------------------------------- bad files

TEST(DepthIo, TumPngErrors) {
  const std::string missing = TempPath("missing.png");
  std::remove(missing.c_str());
  auto r = ReadTumDepthPng(missing);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kIo);
  EXPECT_NE(r.error().message.find(missing), std::string::npos);

  const std::string small = TempPath("small.png");
  ASSERT_TRUE(cv::imwrite(small, cv::Mat(240, 320, CV_16UC1, cv::Scalar(5000))));
  r = ReadTumDepthPng(small);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(r.error().message.find(small), std::string::npos);
  EXPECT_NE(r.error().message.find("320x240"), std::string::npos);
  auto ok = ReadTumDepthPng(small, 5000.0, ImageSize{320, 240});  // the right size is fine
  ASSERT_TRUE(ok.ok());
  EXPECT_FLOAT_EQ(ok->depth_m[0], 1.0f);

  const std::string eight = TempPath("eight.png");
  ASSERT_TRUE(cv::imwrite(eight, cv::Mat(480, 640, CV_8UC1, cv::Scalar(7))));
  r = ReadTumDepthPng(eight);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
  EXPECT_NE(r.error().message.find("16-bit"), std::string::npos);

  const std::string rgb = TempPath("rgb16.png");
  ASSERT_TRUE(cv::imwrite(rgb, cv::Mat(480, 640, CV_16UC3, cv::Scalar(1, 2, 3))));
  EXPECT_EQ(ReadTumDepthPng(rgb).error().kind, ErrorKind::kInconsistent);

  // A PNG whose header declares 60000 x 60000 is refused from its header, before any
  // decoding (the decoder would otherwise allocate 7 GB for it).
  {
    std::vector<uint8_t> huge = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R',
                                 0, 0, 0xea, 0x60, 0, 0, 0xea, 0x60, 16, 0, 0, 0, 0, 0, 0, 0, 0};
    const std::vector<uint8_t> iend = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    huge.insert(huge.end(), iend.begin(), iend.end());
    auto h = DecodeTumDepthPng(huge, "huge.png");
    ASSERT_FALSE(h.ok());
    EXPECT_EQ(h.error().kind, ErrorKind::kInconsistent);
    EXPECT_NE(h.error().message.find("60000x60000"), std::string::npos) << h.error().message;
  }

  const std::string garbage = TempPath("garbage.png");
  WriteBytes(garbage, {'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'a', 'g', 'e'});
  r = ReadTumDepthPng(garbage);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kParse);
  EXPECT_NE(r.error().message.find(garbage), std::string::npos);

  // A real-looking PNG cut in half.
  const std::string full = TempPath("full.png"), cut = TempPath("cut.png");
  cv::Mat noise(480, 640, CV_16UC1);
  cv::randu(noise, 0, 60000);  // incompressible, so half the file is half the rows
  ASSERT_TRUE(cv::imwrite(full, noise));
  std::ifstream in(full, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.resize(bytes.size() / 2);
  WriteBytes(cut, bytes);
  r = ReadTumDepthPng(cut);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kParse);
  EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
  ASSERT_TRUE(ReadTumDepthPng(full).ok());
  for (const auto& p : {small, eight, rgb, garbage, full, cut}) std::remove(p.c_str());
}

TEST(DepthIo, RawPgmParser) {
  // Little-endian samples: bytes 03 04 are 0x0403 = 1027.
  auto f = ParseKinectRawPgm(Pgm("P5\n# a comment\n2 1\n65535\n", {0x0403, 2047}));
  ASSERT_TRUE(f.ok()) << f.error().ToString();
  EXPECT_EQ(f->width, 2);
  EXPECT_EQ(f->height, 1);
  EXPECT_EQ(f->samples, (std::vector<uint16_t>{1027, 2047}));
  DisparityStats st;
  const DepthImage im = DisparityToDepth(*f, KinectDisparityCalibration{}, &st);
  EXPECT_FLOAT_EQ(im.depth_m[0], static_cast<float>(351.3 / (1092.5 - 1027)));
  EXPECT_EQ(im.depth_m[1], 0.0f);
  EXPECT_EQ(st.no_reading, 1);
  // d >= p2 and depths beyond max_depth are no data (d = 1092 would be 702 m).
  auto far = ParseKinectRawPgm(Pgm("P5 3 1 65535\n", {1092, 1093, 1500}));
  ASSERT_TRUE(far.ok());
  DisparityToDepth(*far, KinectDisparityCalibration{}, &st);
  EXPECT_EQ(st.out_of_domain, 3);
  EXPECT_EQ(st.no_reading, 0);
}

// The depth image holds floats: a depth is judged as stored, so a calibration the
// file may give (any finite max_depth_m, depth_param1 > 0) never yields a depth above
// max_depth_m, an infinite one, or a zero that the stats count as a reading.
TEST(DepthIo, DisparityToDepthJudgesTheStoredFloat) {
  struct Case {
    double p1, p2, max_depth_m;
    uint16_t d;
  };
  const std::vector<Case> cases{
      {2.0, 248.0, 0.1, 228},       // 0.1 exactly in double; its float is above 0.1
      {1e300, 1.0, 1e300, 0},       // finite in double, infinite as a float
      {1e-300, 1000.0, 10.0, 0},    // positive in double, 0 as a float
  };
  for (const Case& c : cases) {
    KinectDisparityCalibration cal;
    cal.depth_param1 = c.p1;
    cal.depth_param2 = c.p2;
    cal.max_depth_m = c.max_depth_m;
    ASSERT_TRUE(cal.validate().ok());
    KinectRawFrame f{1, 1, 65535, {c.d}};
    DisparityStats st;
    const DepthImage im = DisparityToDepth(f, cal, &st);
    const float z = im.depth_m[0];
    EXPECT_TRUE(std::isfinite(z) && z >= 0.0f && z <= c.max_depth_m) << "p1 " << c.p1 << ": depth " << z;
    EXPECT_EQ(z == 0.0f ? 1 : 0, st.no_reading + st.out_of_domain) << "p1 " << c.p1;
  }

  struct Bad {
    std::vector<uint8_t> bytes;
    ErrorKind kind;
  };
  const std::vector<Bad> bad{
      {{}, ErrorKind::kParse},
      {Pgm("P2 1 1 65535\n", {5}), ErrorKind::kParse},
      {Pgm("P5 1 1 255\n", {5}), ErrorKind::kOutOfRange},         // 8-bit: not disparity
      {Pgm("P5 0 1 65535\n", {}), ErrorKind::kOutOfRange},
      {Pgm("P5 5000 1 65535\n", {}), ErrorKind::kOutOfRange},
      {Pgm("P5 1 1 99999999999\n", {5}), ErrorKind::kOutOfRange},  // no overflow
      {Pgm("P5 2 2 65535\n", {1, 2, 3}), ErrorKind::kInconsistent},  // truncated
      {Pgm("P5 1 1 65535\n", {1, 2}), ErrorKind::kInconsistent},     // trailing data
      {Pgm("P5 1 1 1000\n", {2047}), ErrorKind::kInconsistent},      // sample above maxval
      {Pgm("P5 1 1", {}), ErrorKind::kParse},
      {Pgm("P5 x 1 65535\n", {5}), ErrorKind::kParse},
      {Pgm("P51 1 65535\n", {5}), ErrorKind::kParse},
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    auto r = ParseKinectRawPgm(bad[i].bytes);
    ASSERT_FALSE(r.ok()) << "case " << i;
    EXPECT_EQ(r.error().kind, bad[i].kind) << "case " << i << ": " << r.error().ToString();
  }
  // Half of the real frame: truncated, and the error names the file.
  const std::string nyu = kNyuDir + "/NYU_depth.pgm";
  if (fs::exists(nyu)) {
    std::ifstream in(nyu, std::ios::binary);
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bytes.resize(bytes.size() / 2);
    const std::string cut = TempPath("cut.pgm");
    WriteBytes(cut, bytes);
    auto r = ReadKinectRawDisparityPgm(cut, KinectDisparityCalibration{});
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().kind, ErrorKind::kInconsistent);
    EXPECT_NE(r.error().message.find(cut), std::string::npos);
    EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
    std::remove(cut.c_str());
  }
  EXPECT_EQ(ReadKinectRawDisparityPgm(TempPath("nothing.pgm"), {}).error().kind, ErrorKind::kIo);
}

TEST(DepthIo, TextFileErrors) {
  auto a = ParseTumAssociations("# header\n\n1 rgb/a.png 2 depth/a.png 3 0 0 0 0 0 0 1\n1 rgb/b.png 2\n", "assoc.txt");
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().kind, ErrorKind::kParse);
  EXPECT_EQ(a.error().message.rfind("assoc.txt:4: ", 0), 0u) << a.error().message;
  EXPECT_FALSE(ParseTumAssociations("1 r 2 d 3 0 0 0 0 0 0 2\n", "q").ok());    // not a unit quaternion
  EXPECT_FALSE(ParseTumAssociations("1 r 2 d 3 0 0 nan 0 0 0 1\n", "n").ok());  // not finite
  auto one = ParseTumAssociations("1 r 2 d 3 4 5 6 0 0 0 1", "x");  // no final newline
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->size(), 1u);
  EXPECT_DOUBLE_EQ(one->front().tz_m, 6.0);

  // Identity rotation: the optical axis is camera z = world z (vertical): no heading.
  EXPECT_EQ(TumGroundPose(one->front()).error().kind, ErrorKind::kOutOfRange);
  // Camera z along world +y (a -90° turn about x): yaw +90°.
  TumFrame level = one->front();
  level.qx = -std::sqrt(0.5), level.qw = std::sqrt(0.5);
  auto p = TumGroundPose(level);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->yaw_rad, M_PI / 2, 1e-12);

  // Only column-0 keys count: the indented ros_default block does not stand in.
  auto cam = ParseTumCameraYaml("fy: 1\ncx: 2\ncy: 3\nros_default:\n  fx: 525.0\n", "camera.yaml");
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.error().message.find("camera.yaml: fx missing"), std::string::npos) << cam.error().message;
  auto cam2 = ParseTumCameraYaml("fx: 500 # comment\nfy: 501\ncx: 320\ncy: 240\nimage_width: 320\n", "c");
  ASSERT_TRUE(cam2.ok()) << cam2.error().ToString();
  EXPECT_DOUBLE_EQ(cam2->intrinsics.fx_px, 500.0);
  EXPECT_EQ(cam2->size.width, 320);
  EXPECT_EQ(cam2->size.height, 480);
  EXPECT_FALSE(ParseTumCameraYaml("fx: abc\nfy: 1\ncx: 2\ncy: 3\n", "c").ok());
  EXPECT_FALSE(ParseTumCameraYaml("fx: -5\nfy: 1\ncx: 2\ncy: 3\n", "c").ok());
  EXPECT_FALSE(ParseKinectCalibrationYaml("depth_param1: 351.3\n", "k").ok());
  EXPECT_FALSE(ParseKinectCalibrationYaml("depth_param1: 351.3\ndepth_param2: 1092.5\n", "k").ok());  // no depth_camera
  EXPECT_EQ(ReadTumCameraYaml(TempPath("none.yaml")).error().kind, ErrorKind::kIo);
}

}  // namespace
}  // namespace tessera
