// Bad-input matrix, rows "depth files" (components/DepthImageIo, docs/reliability.md):
// TUM 16-bit depth PNG, TUM associations.txt, TUM camera.yaml, raw Kinect disparity
// PGM and its calibration YAML. The parsers are pure and return the error; the depth
// command (components/DepthFrameReplay.cc) counts a rejected frame and goes on, and stops at a
// bad associations or calibration file. A rejected frame yields no image, so nothing
// reaches the map; the tests check the error and that the good input still parses.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "components/DepthImageIo.h"
#include "support/TempDir.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::FailsWith;

// ---------------------------------------------------------------- TUM depth PNG

std::vector<uint8_t> Png(int width, int height, int type = CV_16UC1) {
  cv::Mat img(height, width, type, cv::Scalar(5000));
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(".png", img, bytes));
  return bytes;
}

// After editing IHDR fields: a hostile file carries a valid CRC, so the field checks
// (not the CRC check) must refuse it.
void FixIhdrCrc(std::vector<uint8_t>& png) {
  const uint32_t crc = static_cast<uint32_t>(crc32(0L, png.data() + 12, 17));  // type + 13 data bytes
  for (int i = 0; i < 4; ++i) png[29 + i] = static_cast<uint8_t>(crc >> (24 - 8 * i));
}

TEST(BadInput, DepthPng_Truncated) {
  const std::vector<uint8_t> good = Png(640, 480);
  ASSERT_TRUE(DecodeTumDepthPng(good, "good.png").ok());
  const std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<long>(good.size() / 2));
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(cut, "cut.png"), ErrorKind::kParse, "cut.png: truncated PNG"));
  // Cut in the image data but with the end chunk put back: the decoder itself fails.
  std::vector<uint8_t> spliced(good.begin(), good.begin() + 200);
  spliced.insert(spliced.end(), good.end() - 12, good.end());
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(spliced, "spliced.png"), ErrorKind::kParse,
                        "spliced.png: truncated PNG (chunk at byte"));
  std::vector<uint8_t> flipped = good;
  flipped[good.size() / 2] ^= 0x40;  // one bit of the image data
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(flipped, "flipped.png"), ErrorKind::kParse, "CRC mismatch"));
  const std::vector<uint8_t> header(good.begin(), good.begin() + 20);
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(header, "h.png"), ErrorKind::kParse, "not a PNG file"));
}

TEST(BadInput, DepthPng_Oversized) {
  // The header declares 100000 x 100000: refused before the decoder allocates 20 GB.
  std::vector<uint8_t> huge = Png(640, 480);
  for (int at : {16, 20}) {
    huge[at] = 0x00, huge[at + 1] = 0x01, huge[at + 2] = 0x86, huge[at + 3] = 0xa0;  // 100000
  }
  FixIhdrCrc(huge);
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(huge, "huge.png"), ErrorKind::kInconsistent,
                        "depth image is 100000x100000, expected 640x480"));
  // A file larger than any depth frame is refused before it is read.
  TempDir dir;
  const std::string big = dir.sparse("big.png", kMaxDepthInputFileBytes + 1);
  EXPECT_TRUE(FailsWith(ReadTumDepthPng(big), ErrorKind::kOutOfRange, "bytes, more than the"));
}

TEST(BadInput, DepthPng_NaN) {
  // The samples are 16-bit integers (no NaN); the one float input is depth_scale.
  const std::vector<uint8_t> good = Png(640, 480);
  for (double scale : {std::nan(""), HUGE_VAL})
    EXPECT_TRUE(FailsWith(DecodeTumDepthPng(good, "d.png", scale), ErrorKind::kInvalidArgument, "depth_scale"));
}

TEST(BadInput, DepthPng_Negative) {
  const std::vector<uint8_t> good = Png(640, 480);
  for (double scale : {-5000.0, 0.0})
    EXPECT_TRUE(FailsWith(DecodeTumDepthPng(good, "d.png", scale), ErrorKind::kInvalidArgument, "depth_scale"));
}

TEST(BadInput, DepthPng_InconsistentSizes) {
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(Png(320, 240), "small.png"), ErrorKind::kInconsistent,
                        "small.png: depth image is 320x240, expected 640x480"));
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(Png(640, 480, CV_8UC1), "eight.png"), ErrorKind::kInconsistent,
                        "must be 16-bit greyscale, header says bit depth 8"));
  EXPECT_TRUE(
      FailsWith(DecodeTumDepthPng(Png(640, 480, CV_16UC3), "rgb.png"), ErrorKind::kInconsistent, "colour type 2"));
}

TEST(BadInput, DepthPng_UnknownEnum) {
  // PNG colour type and bit depth are enumerations: values the format does not define.
  std::vector<uint8_t> type = Png(640, 480);
  type[25] = 5;  // no colour type 5 in PNG
  FixIhdrCrc(type);
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(type, "t.png"), ErrorKind::kInconsistent, "colour type 5"));
  std::vector<uint8_t> depth = Png(640, 480);
  depth[24] = 7;
  FixIhdrCrc(depth);
  EXPECT_TRUE(FailsWith(DecodeTumDepthPng(depth, "b.png"), ErrorKind::kInconsistent, "bit depth 7"));
}

// ---------------------------------------------------------------- TUM associations.txt

const char* kGoodLine1 = "1305031229.5288 rgb/1.png 1305031229.5288 depth/1.png 1305031229.5300 1 2 3 0 0 0 1\n";
const char* kGoodLine2 = "1305031229.6968 rgb/2.png 1305031229.6968 depth/2.png 1305031229.6970 1 2 3 0 0 0 1\n";

std::string Assoc(const std::string& line) { return std::string("# header\n") + kGoodLine1 + line; }

TEST(BadInput, TumAssociations_Truncated) {
  ASSERT_TRUE(ParseTumAssociations(Assoc(kGoodLine2), "a.txt").ok());
  EXPECT_TRUE(FailsWith(ParseTumAssociations(Assoc("1305031229.6968 rgb/2.png 1305031229.69"), "a.txt"),
                        ErrorKind::kParse, "a.txt:3: expected 12 fields"));
}

TEST(BadInput, TumAssociations_Oversized) {
  TempDir dir;
  EXPECT_TRUE(FailsWith(ReadTumAssociations(dir.sparse("associations.txt", kMaxDepthInputFileBytes + 1)),
                        ErrorKind::kOutOfRange, "bytes, more than the"));
  EXPECT_TRUE(FailsWith(ParseTumAssociations(Assoc("1 r 2 d 3 1e400 0 0 0 0 0 1\n"), "a.txt"), ErrorKind::kParse,
                        "a.txt:3: field 6 '1e400' is not a finite number"));
}

TEST(BadInput, TumAssociations_NaN) {
  EXPECT_TRUE(FailsWith(
      ParseTumAssociations(Assoc("1305031229.6968 r 1305031229.6968 d 1305031229.6970 nan 2 3 0 0 0 1\n"), "a.txt"),
      ErrorKind::kParse, "a.txt:3: field 6 'nan' is not a finite number"));
  EXPECT_TRUE(FailsWith(ParseTumAssociations(Assoc("1305031229.6968 r inf d 1305031229.6970 1 2 3 0 0 0 1\n"), "a.txt"),
                        ErrorKind::kParse, "field 3 'inf' is not a finite number"));
}

TEST(BadInput, TumAssociations_Negative) {
  EXPECT_TRUE(
      FailsWith(ParseTumAssociations(Assoc("-1305031229.7 r -1305031229.7 d -1305031229.7 1 2 3 0 0 0 1\n"), "a.txt"),
                ErrorKind::kOutOfRange, "a.txt:3: timestamp -1305031229.7"));
  // Negative positions are ordinary.
  EXPECT_TRUE(
      ParseTumAssociations(Assoc("1305031229.6968 r 1305031229.6968 d 1305031229.6970 -1 -2 -3 0 0 0 1\n"), "a.txt")
          .ok());
}

TEST(BadInput, TumAssociations_InconsistentSizes) {
  EXPECT_TRUE(FailsWith(
      ParseTumAssociations(Assoc("1305031229.6968 r 1305031229.6968 d 1305031229.6970 1 2 3 0 0 0 1 extra\n"), "a.txt"),
      ErrorKind::kParse,
      "a.txt:3: expected 12 fields (rgb_ts rgb_file depth_ts depth_file gt_ts tx ty tz qx qy qz qw), got 13"));
  // Four numbers that must form a unit quaternion.
  EXPECT_TRUE(FailsWith(
      ParseTumAssociations(Assoc("1305031229.6968 r 1305031229.6968 d 1305031229.6970 1 2 3 0 0 0 2\n"), "a.txt"),
      ErrorKind::kParse, "quaternion norm 2.000000 is not 1"));
}

TEST(BadInput, TumAssociations_DuplicateOrOutOfOrder) {
  EXPECT_TRUE(FailsWith(ParseTumAssociations(Assoc(kGoodLine1), "a.txt"), ErrorKind::kInconsistent,
                        "a.txt:3: depth timestamp 1305031229.528800 is not after the previous frame's "
                        "1305031229.528800 (line 2): duplicate or out of order"));
  EXPECT_TRUE(FailsWith(ParseTumAssociations(std::string(kGoodLine2) + kGoodLine1, "a.txt"), ErrorKind::kInconsistent,
                        "a.txt:2: depth timestamp 1305031229.528800 is not after"));
}

TEST(BadInput, TumAssociations_FarTimestamps) {
  // Relative to the previous frame (no wall clock: the recordings are from 2011).
  EXPECT_TRUE(
      FailsWith(ParseTumAssociations(Assoc("1305038429.6 r 1305038429.6 d 1305038429.6 1 2 3 0 0 0 1\n"), "a.txt"),
                ErrorKind::kOutOfRange, "a.txt:3: depth timestamp 1305038429.600000 is 7200.07"));
  EXPECT_TRUE(FailsWith(ParseTumAssociations("5000000000 r 5000000000 d 5000000000 1 2 3 0 0 0 1\n", "a.txt"),
                        ErrorKind::kOutOfRange, "a.txt:1: timestamp 5000000000.000000 s outside [0, 2^32[ s"));
  // Far in the past of the previous frame is "not after" it.
  EXPECT_TRUE(FailsWith(ParseTumAssociations(Assoc("100.0 r 100.0 d 100.0 1 2 3 0 0 0 1\n"), "a.txt"),
                        ErrorKind::kInconsistent, "duplicate or out of order"));
}

// ---------------------------------------------------------------- TUM camera.yaml

const std::string kCamera = "fx: 517.3\nfy: 516.5\ncx: 318.6\ncy: 255.3\n";

TEST(BadInput, TumCameraYaml_Truncated) {
  ASSERT_TRUE(ParseTumCameraYaml(kCamera, "camera.yaml").ok());
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml("fx: 517.3\nfy: 516.5\ncx: 318.6\n", "camera.yaml"), ErrorKind::kParse,
                        "camera.yaml: cy missing"));
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml("fx: 517.3\nfy: 516.5\ncx: 318.6\ncy:", "camera.yaml"), ErrorKind::kParse,
                        "camera.yaml: cy: '' is not a finite number"));
}

TEST(BadInput, TumCameraYaml_Oversized) {
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml(kCamera + "image_width: 100000\n", "camera.yaml"), ErrorKind::kParse,
                        "image_width/image_height must be whole numbers in 1..16384"));
  TempDir dir;
  EXPECT_TRUE(FailsWith(ReadTumCameraYaml(dir.sparse("camera.yaml", kMaxDepthInputFileBytes + 1)),
                        ErrorKind::kOutOfRange, "bytes, more than the"));
}

TEST(BadInput, TumCameraYaml_NaN) {
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml("fx: nan\nfy: 516.5\ncx: 318.6\ncy: 255.3\n", "camera.yaml"),
                        ErrorKind::kParse, "camera.yaml: fx: 'nan' is not a finite number"));
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml(kCamera + "depth_scale: inf\n", "camera.yaml"), ErrorKind::kParse,
                        "depth_scale: 'inf' is not a finite number"));
}

TEST(BadInput, TumCameraYaml_Negative) {
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml("fx: -517.3\nfy: 516.5\ncx: 318.6\ncy: 255.3\n", "camera.yaml"),
                        ErrorKind::kInvalidArgument, "camera.yaml: focal lengths"));
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml(kCamera + "depth_scale: -5000\n", "camera.yaml"), ErrorKind::kParse,
                        "depth_scale must be > 0"));
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml(kCamera + "image_height: -480\n", "camera.yaml"), ErrorKind::kParse,
                        "image_width/image_height"));
}

TEST(BadInput, TumCameraYaml_InconsistentSizes) {
  EXPECT_TRUE(FailsWith(ParseTumCameraYaml(kCamera + "image_width: 320\nimage_height: 240\n", "camera.yaml"),
                        ErrorKind::kInconsistent,
                        "camera.yaml: principal point (318.600000, 255.300000) px lies outside the 320x240 image"));
  EXPECT_TRUE(ParseTumCameraYaml(kCamera + "image_width: 640\nimage_height: 480\n", "camera.yaml").ok());
}

// ---------------------------------------------------------------- raw Kinect PGM

std::vector<uint8_t> Pgm(const std::string& header, size_t sample_bytes, uint8_t fill = 0x10) {
  std::vector<uint8_t> b(header.begin(), header.end());
  b.insert(b.end(), sample_bytes, fill);
  return b;
}

TEST(BadInput, KinectPgm_Truncated) {
  ASSERT_TRUE(ParseKinectRawPgm(Pgm("P5 640 480 65535\n", 640 * 480 * 2)).ok());
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 640 480 65535\n", 640 * 480)), ErrorKind::kInconsistent,
                        "truncated: 307200 sample bytes after the header, 640x480 needs 614400"));
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 640 48", 0)), ErrorKind::kParse, "height is not followed"));
}

TEST(BadInput, KinectPgm_Oversized) {
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 5000 480 65535\n", 16)), ErrorKind::kOutOfRange,
                        "PGM size 5000x480 outside 1..4096"));
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 6400000000 480 65535\n", 16)), ErrorKind::kOutOfRange,
                        "PGM width is too large"));
  TempDir dir;
  EXPECT_TRUE(FailsWith(
      ReadKinectRawDisparityPgm(dir.sparse("big.pgm", kMaxDepthInputFileBytes + 1), KinectDisparityCalibration{}),
      ErrorKind::kOutOfRange, "bytes, more than the"));
}

TEST(BadInput, KinectPgm_Negative) {
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 -640 480 65535\n", 16)), ErrorKind::kParse, "expected width"));
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 640 480 -1\n", 16)), ErrorKind::kParse, "expected maxval"));
}

TEST(BadInput, KinectPgm_InconsistentSizes) {
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 320 240 65535\n", 640 * 480 * 2)), ErrorKind::kInconsistent,
                        "trailing data: 614400 sample bytes after the header, 320x240 needs 153600"));
  // Samples above the declared maxval contradict the header.
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 2 2 2047\n", 8, 0xff)), ErrorKind::kInconsistent,
                        "sample 0 = 65535 exceeds maxval 2047"));
}

TEST(BadInput, KinectPgm_UnknownEnum) {
  // The Netpbm magic is the format's enumeration: only binary greyscale (P5) is a frame.
  for (const char* magic : {"P6", "P2", "P9", "Q5"})
    EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm(std::string(magic) + " 2 2 65535\n", 8)), ErrorKind::kParse,
                          "not a binary PGM"));
  EXPECT_TRUE(FailsWith(ParseKinectRawPgm(Pgm("P5 2 2 255\n", 4)), ErrorKind::kOutOfRange, "maxval 255 is not 16-bit"));
}

// ---------------------------------------------------------------- Kinect calibration YAML

const std::string kDepthCamera = "depth_camera:\n  fx: 582.6\n  fy: 582.7\n  cx: 313.0\n  cy: 238.4\n";

TEST(BadInput, KinectCalibrationYaml_Truncated) {
  ASSERT_TRUE(ParseKinectCalibrationYaml("depth_param1: 351.3\ndepth_param2: 1092.5\n" + kDepthCamera, "k.yaml").ok());
  EXPECT_TRUE(FailsWith(ParseKinectCalibrationYaml("depth_param1: 351.3\n", "k.yaml"), ErrorKind::kParse,
                        "k.yaml: depth_param2 missing"));
  EXPECT_TRUE(FailsWith(
      ParseKinectCalibrationYaml("depth_param1: 351.3\ndepth_param2: 1092.5\ndepth_camera:\n  fx: 582.6\n", "k.yaml"),
      ErrorKind::kParse, "k.yaml: depth_camera.fy missing"));
}

TEST(BadInput, KinectCalibrationYaml_Oversized) {
  EXPECT_TRUE(
      FailsWith(ParseKinectCalibrationYaml(
                    "depth_param1: 351.3\ndepth_param2: 1092.5\nno_reading_value: 70000\n" + kDepthCamera, "k.yaml"),
                ErrorKind::kParse, "no_reading_value must be a whole number in 0..65535"));
  EXPECT_TRUE(FailsWith(ParseKinectCalibrationYaml("depth_param1: 351.3\ndepth_param2: 1e6\n" + kDepthCamera, "k.yaml"),
                        ErrorKind::kInvalidArgument, "depth_param2 must be in ]0, 65536]"));
}

TEST(BadInput, KinectCalibrationYaml_NaN) {
  EXPECT_TRUE(
      FailsWith(ParseKinectCalibrationYaml("depth_param1: nan\ndepth_param2: 1092.5\n" + kDepthCamera, "k.yaml"),
                ErrorKind::kParse, "k.yaml: depth_param1: 'nan' is not a finite number"));
  EXPECT_TRUE(FailsWith(ParseKinectCalibrationYaml(
                            "depth_param1: 351.3\ndepth_param2: 1092.5\nmax_depth_m: inf\n" + kDepthCamera, "k.yaml"),
                        ErrorKind::kParse, "max_depth_m: 'inf' is not a finite number"));
}

TEST(BadInput, KinectCalibrationYaml_Negative) {
  EXPECT_TRUE(
      FailsWith(ParseKinectCalibrationYaml("depth_param1: -351.3\ndepth_param2: 1092.5\n" + kDepthCamera, "k.yaml"),
                ErrorKind::kInvalidArgument, "k.yaml: depth_param1 must be finite and > 0"));
  EXPECT_TRUE(FailsWith(ParseKinectCalibrationYaml(
                            "depth_param1: 351.3\ndepth_param2: 1092.5\nmax_depth_m: -10\n" + kDepthCamera, "k.yaml"),
                        ErrorKind::kInvalidArgument, "max_depth_m must be finite and > 0"));
  EXPECT_TRUE(
      FailsWith(ParseKinectCalibrationYaml(
                    "depth_param1: 351.3\ndepth_param2: 1092.5\nno_reading_value: -1\n" + kDepthCamera, "k.yaml"),
                ErrorKind::kParse, "no_reading_value must be a whole number"));
}

}  // namespace
}  // namespace tessera
