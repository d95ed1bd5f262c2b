#include "components/DepthImageIo.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <optional>

#include "core/Check.h"

namespace tessera {

namespace {

Expected<std::vector<uint8_t>> ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorKind::kIo, path + ": cannot open for reading");
  // One sized read: istreambuf_iterator is far slower on a whole frame.
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return MakeError(ErrorKind::kIo, path + ": cannot determine the file size");
  if (size > kMaxDepthInputFileBytes)
    return MakeError(ErrorKind::kOutOfRange, path + ": " + std::to_string(size) + " bytes, more than the " +
                                                 std::to_string(kMaxDepthInputFileBytes) + " accepted");
  in.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (!in.read(reinterpret_cast<char*>(bytes.data()), size)) return MakeError(ErrorKind::kIo, path + ": read failed");
  return bytes;
}

Expected<std::string> ReadFileText(const std::string& path) {
  auto bytes = ReadFileBytes(path);
  if (!bytes) return bytes.error();
  return std::string(bytes->begin(), bytes->end());
}

Error Named(const std::string& path, Error e) {
  e.message = path + ": " + e.message;
  return e;
}

bool IsSpace(uint8_t c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(static_cast<uint8_t>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && IsSpace(static_cast<uint8_t>(s.back()))) s.remove_suffix(1);
  return s;
}

std::optional<double> ParseDouble(std::string_view s) {
  s = Trim(s);
  double v = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

// ---------------------------------------------------------------- TUM PNG

Expected<DepthImage> ReadTumDepthPng(const std::string& path, double depth_scale, ImageSize expected) {
  if (!(std::isfinite(depth_scale) && depth_scale > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "depth_scale must be finite and > 0");
  auto bytes = ReadFileBytes(path);
  if (!bytes) return bytes.error();
  return DecodeTumDepthPng(*bytes, path, depth_scale, expected);
}

Expected<DepthImage> DecodeTumDepthPng(std::span<const uint8_t> bytes, std::string_view source, double depth_scale,
                                       ImageSize expected) {
  const std::string path(source);
  if (!(std::isfinite(depth_scale) && depth_scale > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "depth_scale must be finite and > 0");
  // Checked here so that libpng never sees (and prints about) a non-PNG or cut file.
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static constexpr uint8_t kIend[8] = {'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};  // type + CRC of the last chunk
  if (bytes.size() < 8 + 25 + 12 || !std::equal(kSignature, kSignature + 8, bytes.begin()))
    return MakeError(ErrorKind::kParse, path + ": not a PNG file");
  if (!std::equal(kIend, kIend + 8, bytes.end() - 8))
    return MakeError(ErrorKind::kParse, path + ": truncated PNG (no IEND chunk at the end)");
  // The header chunk is read before decoding, so that a PNG declaring a huge image
  // is refused without the decoder allocating for it.
  static constexpr uint8_t kIhdr[8] = {0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  if (!std::equal(kIhdr, kIhdr + 8, bytes.begin() + 8))
    return MakeError(ErrorKind::kParse, path + ": PNG does not start with its IHDR chunk");
  const auto be32 = [&](size_t at) {
    return (uint32_t{bytes[at]} << 24) | (uint32_t{bytes[at + 1]} << 16) | (uint32_t{bytes[at + 2]} << 8) |
           uint32_t{bytes[at + 3]};
  };
  const uint32_t header_w = be32(16), header_h = be32(20);
  const int bit_depth = bytes[24], colour_type = bytes[25];
  if (bit_depth != 16 || colour_type != 0)
    return MakeError(ErrorKind::kInconsistent, path + ": depth PNG must be 16-bit greyscale, header says bit depth " +
                                                   std::to_string(bit_depth) + ", colour type " +
                                                   std::to_string(colour_type));
  if (header_w != static_cast<uint32_t>(expected.width) || header_h != static_cast<uint32_t>(expected.height))
    return MakeError(ErrorKind::kInconsistent, path + ": depth image is " + std::to_string(header_w) + "x" +
                                                   std::to_string(header_h) + ", expected " +
                                                   std::to_string(expected.width) + "x" + std::to_string(expected.height));
  // Every chunk must fit and carry its CRC, up to IEND at the very end: libpng then
  // meets no cut or corrupted chunk (it would print about it on stderr).
  for (size_t at = 8;;) {
    if (bytes.size() - at < 12)
      return MakeError(ErrorKind::kParse, path + ": truncated PNG (chunk header at byte " + std::to_string(at) + ")");
    const uint32_t length = be32(at);
    if (length > bytes.size() - at - 12)
      return MakeError(ErrorKind::kParse, path + ": truncated PNG (chunk at byte " + std::to_string(at) + " declares " +
                                              std::to_string(length) + " bytes, " +
                                              std::to_string(bytes.size() - at - 12) + " follow)");
    const uint32_t crc = static_cast<uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(bytes.data() + at + 4), static_cast<uInt>(length + 4)));
    if (crc != be32(at + 8 + length))
      return MakeError(ErrorKind::kParse,
                       path + ": corrupt PNG (CRC mismatch in the chunk at byte " + std::to_string(at) + ")");
    const bool iend = std::equal(kIend, kIend + 4, bytes.begin() + static_cast<long>(at) + 4);
    at += 12 + length;
    if (iend) {
      if (at != bytes.size()) return MakeError(ErrorKind::kParse, path + ": data after the PNG's IEND chunk");
      break;
    }
  }
  cv::Mat img;
  try {
    // imdecode on bytes we read: no OpenCV "can't open" warning, one read of the file.
    img = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<uint8_t*>(bytes.data())),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorKind::kParse, path + ": image decoder failed: " + e.what());
  }
  if (img.empty()) return MakeError(ErrorKind::kParse, path + ": not a decodable image");
  if (img.type() != CV_16UC1)
    return MakeError(ErrorKind::kInconsistent, path + ": depth PNG must be 16-bit single channel, got " +
                                                   std::to_string(img.elemSize1() * 8) + "-bit with " +
                                                   std::to_string(img.channels()) + " channel(s)");
  if (img.cols != expected.width || img.rows != expected.height)
    return MakeError(ErrorKind::kInconsistent, path + ": depth image is " + std::to_string(img.cols) + "x" +
                                                   std::to_string(img.rows) + ", expected " +
                                                   std::to_string(expected.width) + "x" + std::to_string(expected.height));
  DepthImage out;
  out.width = img.cols;
  out.height = img.rows;
  out.depth_m.resize(static_cast<size_t>(img.cols) * static_cast<size_t>(img.rows));
  const float inv = static_cast<float>(1.0 / depth_scale);
  for (int v = 0; v < img.rows; ++v) {
    const uint16_t* row = img.ptr<uint16_t>(v);
    float* dst = out.depth_m.data() + static_cast<size_t>(v) * static_cast<size_t>(img.cols);
    for (int u = 0; u < img.cols; ++u) dst[u] = static_cast<float>(row[u]) * inv;  // 0 stays 0: no data
  }
  return out;
}

// ---------------------------------------------------------------- raw Kinect PGM

Status KinectDisparityCalibration::validate() const {
  if (!(std::isfinite(depth_param1) && depth_param1 > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "depth_param1 must be finite and > 0");
  if (!(std::isfinite(depth_param2) && depth_param2 > 0.0 && depth_param2 <= 65536.0))
    return MakeError(ErrorKind::kInvalidArgument, "depth_param2 must be in ]0, 65536]");
  if (no_reading_value < 0 || no_reading_value > 65535)
    return MakeError(ErrorKind::kInvalidArgument, "no_reading_value must be in 0..65535");
  if (!(std::isfinite(max_depth_m) && max_depth_m > 0.0))
    return MakeError(ErrorKind::kInvalidArgument, "max_depth_m must be finite and > 0");
  return OkStatus();
}

namespace {

// Netpbm header token reader: whitespace and '#' comments (to end of line) between tokens.
class PgmHeader {
 public:
  explicit PgmHeader(std::span<const uint8_t> b) : b_(b) {}
  size_t pos() const { return pos_; }
  void skipSeparators() {
    while (pos_ < b_.size()) {
      if (IsSpace(b_[pos_])) {
        ++pos_;
      } else if (b_[pos_] == '#') {
        while (pos_ < b_.size() && b_[pos_] != '\n' && b_[pos_] != '\r') ++pos_;
      } else {
        break;
      }
    }
  }
  // A decimal number of at most 9 digits (no overflow), followed by a separator.
  Expected<int> number(const char* what) {
    skipSeparators();
    int v = 0, digits = 0;
    while (pos_ < b_.size() && b_[pos_] >= '0' && b_[pos_] <= '9') {
      if (++digits > 9) return MakeError(ErrorKind::kOutOfRange, std::string("PGM ") + what + " is too large");
      v = v * 10 + (b_[pos_] - '0');
      ++pos_;
    }
    if (digits == 0) return MakeError(ErrorKind::kParse, std::string("PGM header: expected ") + what);
    if (pos_ >= b_.size() || !(IsSpace(b_[pos_]) || b_[pos_] == '#'))
      return MakeError(ErrorKind::kParse, std::string("PGM header: ") + what + " is not followed by whitespace");
    return v;
  }

 private:
  std::span<const uint8_t> b_;
  size_t pos_ = 0;
};

}  // namespace

Expected<KinectRawFrame> ParseKinectRawPgm(std::span<const uint8_t> bytes) {
  if (bytes.size() < 2 || bytes[0] != 'P' || bytes[1] != '5')
    return MakeError(ErrorKind::kParse, "not a binary PGM (magic 'P5' expected)");
  PgmHeader h(bytes.subspan(2));
  if (bytes.size() < 3 || !(IsSpace(bytes[2]) || bytes[2] == '#'))
    return MakeError(ErrorKind::kParse, "PGM header: 'P5' is not followed by whitespace");
  auto w = h.number("width");
  if (!w) return w.error();
  auto ht = h.number("height");
  if (!ht) return ht.error();
  auto maxval = h.number("maxval");
  if (!maxval) return maxval.error();
  // Exactly one whitespace byte ends the header (a '#' here would be sample data).
  if (!IsSpace(bytes[2 + h.pos()])) return MakeError(ErrorKind::kParse, "PGM header: maxval must end with one whitespace byte");
  const size_t data_start = 2 + h.pos() + 1;
  if (*w < 1 || *w > kMaxRawPgmSidePx || *ht < 1 || *ht > kMaxRawPgmSidePx)
    return MakeError(ErrorKind::kOutOfRange, "PGM size " + std::to_string(*w) + "x" + std::to_string(*ht) +
                                                 " outside 1.." + std::to_string(kMaxRawPgmSidePx));
  if (*maxval < 256 || *maxval > 65535)
    return MakeError(ErrorKind::kOutOfRange, "PGM maxval " + std::to_string(*maxval) +
                                                 " is not 16-bit (256..65535): not a raw disparity frame");
  const size_t count = static_cast<size_t>(*w) * static_cast<size_t>(*ht);
  const size_t have = bytes.size() - data_start;
  if (have != 2 * count)
    return MakeError(ErrorKind::kInconsistent, std::string(have < 2 * count ? "truncated" : "trailing data") + ": " +
                                                   std::to_string(have) + " sample bytes after the header, " +
                                                   std::to_string(*w) + "x" + std::to_string(*ht) + " needs " +
                                                   std::to_string(2 * count));
  KinectRawFrame f;
  f.width = *w;
  f.height = *ht;
  f.maxval = *maxval;
  f.samples.resize(count);
  const uint8_t* p = bytes.data() + data_start;
  for (size_t i = 0; i < count; ++i) {
    // Little-endian despite the Netpbm spec (fakenect/NYU dumps; README §3).
    const uint16_t s = static_cast<uint16_t>(p[2 * i] | (p[2 * i + 1] << 8));
    if (s > *maxval)
      return MakeError(ErrorKind::kInconsistent, "sample " + std::to_string(i) + " = " + std::to_string(s) +
                                                     " exceeds maxval " + std::to_string(*maxval));
    f.samples[i] = s;
  }
  return f;
}

DepthImage DisparityToDepth(const KinectRawFrame& frame, const KinectDisparityCalibration& c, DisparityStats* stats) {
  TESSERA_CHECK(c.validate().ok());
  TESSERA_CHECK(frame.samples.size() == static_cast<size_t>(frame.width) * static_cast<size_t>(frame.height));
  DepthImage out;
  out.width = frame.width;
  out.height = frame.height;
  out.depth_m.assign(frame.samples.size(), 0.0f);
  DisparityStats st;
  bool any = false;
  for (size_t i = 0; i < frame.samples.size(); ++i) {
    const int d = frame.samples[i];
    if (d == c.no_reading_value) {
      ++st.no_reading;
      continue;
    }
    const double depth = d < c.depth_param2 ? c.depth_param1 / (c.depth_param2 - d) : -1.0;
    // Judged as stored: the float of a depth within the domain can round above
    // max_depth_m, overflow to infinity or underflow to 0 (the "no data" value).
    const float z = static_cast<float>(depth);
    if (!(z > 0.0f && z <= c.max_depth_m)) {
      ++st.out_of_domain;
      continue;
    }
    out.depth_m[i] = z;
    st.min_raw = any ? std::min(st.min_raw, d) : d;
    st.max_raw = any ? std::max(st.max_raw, d) : d;
    any = true;
  }
  if (stats != nullptr) *stats = st;
  return out;
}

Expected<DepthImage> ReadKinectRawDisparityPgm(const std::string& path, const KinectDisparityCalibration& calibration,
                                               DisparityStats* stats) {
  if (auto s = calibration.validate(); !s) return s.error();
  auto bytes = ReadFileBytes(path);
  if (!bytes) return bytes.error();
  auto frame = ParseKinectRawPgm(*bytes);
  if (!frame) return Named(path, frame.error());
  return DisparityToDepth(*frame, calibration, stats);
}

// ---------------------------------------------------------------- TUM associations

Expected<std::vector<TumFrame>> ParseTumAssociations(std::string_view text, std::string_view source) {
  std::vector<TumFrame> frames;
  int64_t line_no = 0, previous_line_no = 0;
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
    ++line_no;
    line = Trim(line);
    if (line.empty() || line.front() == '#') continue;
    auto fail = [&](const std::string& why, ErrorKind kind = ErrorKind::kParse) {
      return MakeError(kind, std::string(source) + ":" + std::to_string(line_no) + ": " + why);
    };
    std::vector<std::string_view> f;
    while (!line.empty()) {
      size_t e = 0;
      while (e < line.size() && !IsSpace(static_cast<uint8_t>(line[e]))) ++e;
      f.push_back(line.substr(0, e));
      line = Trim(line.substr(e));
    }
    if (f.size() != 12) return fail("expected 12 fields (rgb_ts rgb_file depth_ts depth_file gt_ts tx ty tz qx qy qz qw), got " +
                                    std::to_string(f.size()));
    double num[10];
    const size_t num_fields[10] = {0, 2, 4, 5, 6, 7, 8, 9, 10, 11};
    for (int i = 0; i < 10; ++i) {
      auto v = ParseDouble(f[num_fields[i]]);
      if (!v) return fail("field " + std::to_string(num_fields[i] + 1) + " '" + std::string(f[num_fields[i]]) + "' is not a finite number");
      num[i] = *v;
    }
    TumFrame fr;
    fr.rgb_stamp_s = num[0];
    fr.rgb_file = std::string(f[1]);
    fr.depth_stamp_s = num[1];
    fr.depth_file = std::string(f[3]);
    fr.gt_stamp_s = num[2];
    fr.tx_m = num[3], fr.ty_m = num[4], fr.tz_m = num[5];
    fr.qx = num[6], fr.qy = num[7], fr.qz = num[8], fr.qw = num[9];
    const double norm = std::sqrt(fr.qx * fr.qx + fr.qy * fr.qy + fr.qz * fr.qz + fr.qw * fr.qw);
    if (std::abs(norm - 1.0) > 1e-3) return fail("quaternion norm " + std::to_string(norm) + " is not 1");
    for (const double stamp : {fr.rgb_stamp_s, fr.depth_stamp_s, fr.gt_stamp_s})
      if (stamp < 0.0 || stamp >= kTumMaxStampS)
        return fail("timestamp " + std::to_string(stamp) + " s outside [0, 2^32[ s", ErrorKind::kOutOfRange);
    if (!frames.empty()) {
      const double previous = frames.back().depth_stamp_s;
      const std::string previous_where = " (line " + std::to_string(previous_line_no) + ")";
      if (!(fr.depth_stamp_s > previous))
        return fail("depth timestamp " + std::to_string(fr.depth_stamp_s) + " is not after the previous frame's " +
                        std::to_string(previous) + previous_where + ": duplicate or out of order",
                    ErrorKind::kInconsistent);
      if (fr.depth_stamp_s - previous > kTumMaxFrameStepS)
        return fail("depth timestamp " + std::to_string(fr.depth_stamp_s) + " is " +
                        std::to_string(fr.depth_stamp_s - previous) + " s after the previous frame's" + previous_where +
                        ", more than " + std::to_string(kTumMaxFrameStepS) + " s",
                    ErrorKind::kOutOfRange);
    }
    previous_line_no = line_no;
    frames.push_back(std::move(fr));
  }
  return frames;
}

Expected<std::vector<TumFrame>> ReadTumAssociations(const std::string& path) {
  auto text = ReadFileText(path);
  if (!text) return text.error();
  return ParseTumAssociations(*text, path);
}

Expected<Pose2> TumGroundPose(const TumFrame& f) {
  const double n = std::sqrt(f.qx * f.qx + f.qy * f.qy + f.qz * f.qz + f.qw * f.qw);
  if (!(n > 0.0 && std::isfinite(n))) return MakeError(ErrorKind::kInvalidArgument, "degenerate quaternion");
  const double x = f.qx / n, y = f.qy / n, z = f.qz / n, w = f.qw / n;
  // Optical axis = camera z axis in the world: the third column of R(q).
  const double ax = 2.0 * (x * z + y * w);
  const double ay = 2.0 * (y * z - x * w);
  const double horizontal = std::hypot(ax, ay);
  if (horizontal < 0.1)
    return MakeError(ErrorKind::kOutOfRange, "optical axis is within 6 degrees of vertical: no ground-plane heading");
  return Pose2{f.tx_m, f.ty_m, std::atan2(ay, ax)};
}

// ---------------------------------------------------------------- YAML-ish

namespace {

// The value of `key` in the block `section` (empty: top level, column 0; else the
// indented lines after a column-0 line "section:"). Comments after '#' are dropped.
std::optional<std::string_view> FindKey(std::string_view text, std::string_view section, std::string_view key) {
  bool in_section = section.empty();
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    if (Trim(line).empty()) continue;
    const bool indented = IsSpace(static_cast<uint8_t>(line.front()));
    if (!section.empty()) {
      if (!indented) {
        in_section = Trim(line) == std::string(section) + ":";
        continue;
      }
      if (!in_section) continue;
      line = Trim(line);
    } else if (indented) {
      continue;
    }
    if (line.size() > key.size() && line.substr(0, key.size()) == key && line[key.size()] == ':')
      return Trim(line.substr(key.size() + 1));
  }
  return std::nullopt;
}

Expected<double> RequiredNumber(std::string_view text, std::string_view source, std::string_view section,
                                std::string_view key) {
  const std::string where = std::string(source) + ": " + (section.empty() ? "" : std::string(section) + ".") + std::string(key);
  auto v = FindKey(text, section, key);
  if (!v) return MakeError(ErrorKind::kParse, where + " missing");
  auto d = ParseDouble(*v);
  if (!d) return MakeError(ErrorKind::kParse, where + ": '" + std::string(*v) + "' is not a finite number");
  return *d;
}

Expected<double> OptionalNumber(std::string_view text, std::string_view source, std::string_view key, double fallback) {
  if (!FindKey(text, "", key)) return fallback;
  return RequiredNumber(text, source, "", key);
}

Expected<PinholeIntrinsics> ReadIntrinsics(std::string_view text, std::string_view source, std::string_view section) {
  PinholeIntrinsics k;
  double* fields[4] = {&k.fx_px, &k.fy_px, &k.cx_px, &k.cy_px};
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    auto v = RequiredNumber(text, source, section, names[i]);
    if (!v) return v.error();
    *fields[i] = *v;
  }
  if (auto s = k.validate(); !s) return Named(std::string(source), s.error());
  return k;
}

bool IsWholeInRange(double v, double lo, double hi) { return v == std::floor(v) && v >= lo && v <= hi; }

}  // namespace

Expected<TumCamera> ParseTumCameraYaml(std::string_view text, std::string_view source) {
  TumCamera cam;
  auto k = ReadIntrinsics(text, source, "");
  if (!k) return k.error();
  cam.intrinsics = *k;
  auto w = OptionalNumber(text, source, "image_width", kKinectImageSize.width);
  if (!w) return w.error();
  auto h = OptionalNumber(text, source, "image_height", kKinectImageSize.height);
  if (!h) return h.error();
  auto scale = OptionalNumber(text, source, "depth_scale", 5000.0);
  if (!scale) return scale.error();
  if (!IsWholeInRange(*w, 1, 16384) || !IsWholeInRange(*h, 1, 16384))
    return MakeError(ErrorKind::kParse, std::string(source) + ": image_width/image_height must be whole numbers in 1..16384");
  if (!(*scale > 0.0)) return MakeError(ErrorKind::kParse, std::string(source) + ": depth_scale must be > 0");
  // A principal point outside the image contradicts the image size (a wrong file or a
  // size for another resolution): every back-projected angle would be off.
  if (!(cam.intrinsics.cx_px >= 0.0 && cam.intrinsics.cx_px <= *w && cam.intrinsics.cy_px >= 0.0 &&
        cam.intrinsics.cy_px <= *h))
    return MakeError(ErrorKind::kInconsistent, std::string(source) + ": principal point (" +
                                                   std::to_string(cam.intrinsics.cx_px) + ", " +
                                                   std::to_string(cam.intrinsics.cy_px) + ") px lies outside the " +
                                                   std::to_string(static_cast<int>(*w)) + "x" +
                                                   std::to_string(static_cast<int>(*h)) + " image");
  cam.size = {static_cast<int>(*w), static_cast<int>(*h)};
  cam.depth_scale = *scale;
  return cam;
}

Expected<TumCamera> ReadTumCameraYaml(const std::string& path) {
  auto text = ReadFileText(path);
  if (!text) return text.error();
  return ParseTumCameraYaml(*text, path);
}

Expected<KinectCalibrationFile> ParseKinectCalibrationYaml(std::string_view text, std::string_view source) {
  KinectCalibrationFile f;
  auto p1 = RequiredNumber(text, source, "", "depth_param1");
  if (!p1) return p1.error();
  auto p2 = RequiredNumber(text, source, "", "depth_param2");
  if (!p2) return p2.error();
  auto nr = OptionalNumber(text, source, "no_reading_value", f.disparity.no_reading_value);
  if (!nr) return nr.error();
  auto maxd = OptionalNumber(text, source, "max_depth_m", f.disparity.max_depth_m);
  if (!maxd) return maxd.error();
  if (!IsWholeInRange(*nr, 0, 65535))
    return MakeError(ErrorKind::kParse, std::string(source) + ": no_reading_value must be a whole number in 0..65535");
  f.disparity.depth_param1 = *p1;
  f.disparity.depth_param2 = *p2;
  f.disparity.no_reading_value = static_cast<int>(*nr);
  f.disparity.max_depth_m = *maxd;
  if (auto s = f.disparity.validate(); !s) return Named(std::string(source), s.error());
  auto k = ReadIntrinsics(text, source, "depth_camera");
  if (!k) return k.error();
  f.depth_intrinsics = *k;
  return f;
}

Expected<KinectCalibrationFile> ReadKinectCalibrationYaml(const std::string& path) {
  auto text = ReadFileText(path);
  if (!text) return text.error();
  return ParseKinectCalibrationYaml(*text, path);
}

}  // namespace tessera
