#include "components/CarmenLogReader.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>

namespace tessera {
namespace {

constexpr size_t kReadChunkBytes = size_t{256} << 10;

// --- Small text helpers -------------------------------------------------------------

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Splits on whitespace. The caller bounds the line length, so the vector is bounded too.
std::vector<std::string_view> Tokenize(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

// A token as it may appear in a message: fuzzed input can hold any byte and any length.
std::string Quote(std::string_view token) {
  constexpr size_t kMaxShown = 24;
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  if (token.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

bool IsRecordType(std::string_view token) {
  if (token.empty() || !(token[0] >= 'A' && token[0] <= 'Z')) return false;
  return std::all_of(token.begin(), token.end(),
                     [](char c) { return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'; });
}

// Builds "line N: <what>" errors and parses fields, so every message names its line.
class FieldParser {
 public:
  FieldParser(int64_t line_number, std::string_view record) : line_(line_number), record_(record) {}

  Error error(ErrorKind kind, const std::string& what) const {
    return MakeError(kind, "line " + std::to_string(line_) + ": " + std::string(record_) + " " + what);
  }

  // Any finite double; `name` says which field for the message.
  std::optional<Error> finite(std::string_view token, const std::string& name, double* out) const {
    const char* first = token.data();
    const char* last = token.data() + token.size();
    // from_chars rejects a leading '+', which some writers emit.
    if (first != last && *first == '+') ++first;
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(first, last, value, std::chars_format::general);
    if (ec == std::errc::result_out_of_range)
      return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is not representable as a double");
    if (ec != std::errc() || ptr != last || first == last)
      return error(ErrorKind::kParse, name + " " + Quote(token) + " is not a number");
    if (!std::isfinite(value)) return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is not finite");
    *out = value;
    return std::nullopt;
  }

  std::optional<Error> integer(std::string_view token, const std::string& name, int64_t* out) const {
    int64_t value = 0;
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (ec == std::errc::result_out_of_range)
      return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is out of range");
    if (ec != std::errc() || ptr != token.data() + token.size())
      return error(ErrorKind::kParse, name + " " + Quote(token) + " is not an integer");
    *out = value;
    return std::nullopt;
  }

  std::optional<Error> range(std::string_view token, size_t index, double* out) const {
    const std::string name = "range " + std::to_string(index);
    if (auto e = finite(token, name, out)) return e;
    if (*out < 0.0) return error(ErrorKind::kOutOfRange, name + " " + Quote(token) + " is negative");
    return std::nullopt;
  }

  std::optional<Error> pose(const std::vector<std::string_view>& t, size_t at, const std::string& name,
                            Pose2* out) const {
    if (auto e = finite(t[at], name + " x", &out->x_m)) return e;
    if (auto e = finite(t[at + 1], name + " y", &out->y_m)) return e;
    if (auto e = finite(t[at + 2], name + " theta", &out->yaw_rad)) return e;
    return std::nullopt;
  }

  // ipc_timestamp hostname logger_timestamp, starting at `at`.
  std::optional<Error> trailer(const std::vector<std::string_view>& t, size_t at, CarmenStamp* out) const;

 private:
  int64_t line_;
  std::string_view record_;
};

// The resolution rule documented on CarmenStamp, from the token's digits and exponent.
// Assumes `token` already parsed as a finite double.
int StampResolutionExp10(std::string_view token) {
  size_t i = 0;
  if (i < token.size() && (token[i] == '-' || token[i] == '+')) ++i;
  int int_digits = 0, frac_digits = 0, leading_zeros = 0;
  bool seen_nonzero = false;
  auto digit = [&](char c) {
    if (!seen_nonzero && c == '0') ++leading_zeros;
    if (c != '0') seen_nonzero = true;
  };
  for (; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i, ++int_digits) digit(token[i]);
  if (i < token.size() && token[i] == '.')
    for (++i; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i, ++frac_digits) digit(token[i]);
  long exponent = 0;
  if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
    ++i;
    bool negative = false;
    if (i < token.size() && (token[i] == '-' || token[i] == '+')) negative = token[i++] == '-';
    // Saturate: the value was finite, so a huge exponent only comes with many zeros.
    for (; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i)
      exponent = std::min(exponent * 10 + (token[i] - '0'), 100000L);
    if (negative) exponent = -exponent;
  }
  const long last_place = exponent - frac_digits;
  if (!seen_nonzero) return static_cast<int>(std::clamp(last_place, -100000L, 100000L));  // zero: stamp unusable anyway
  const long leading_place = exponent + int_digits - 1 - leading_zeros;
  return static_cast<int>(std::clamp(std::min(last_place, leading_place - 5), -100000L, 100000L));
}

std::optional<Error> FieldParser::trailer(const std::vector<std::string_view>& t, size_t at, CarmenStamp* out) const {
  if (auto e = finite(t[at], "ipc_timestamp", &out->value_s)) return e;
  out->resolution_exp10 = StampResolutionExp10(t[at]);
  double logger_s = 0.0;
  return finite(t[at + 2], "logger_timestamp", &logger_s);
}

std::string FieldCountMessage(size_t got, const std::string& expected) {
  return "expects " + expected + ", got " + std::to_string(got) + " fields";
}

// --- Record parsers: `t` includes the record type at t[0] --------------------------

Expected<CarmenLine> ParseParam(const FieldParser& p, const std::vector<std::string_view>& t) {
  // Three shapes occur: "PARAM name value", the old "PARAM name value host ts" and
  // "PARAM name value ipc_ts host logger_ts".
  const size_t fields = t.size() - 1;
  if (fields != 2 && fields != 4 && fields != 5)
    return p.error(ErrorKind::kInconsistent,
                   FieldCountMessage(fields, "2, 4 or 5 fields (name value [[ipc_timestamp] hostname timestamp])"));
  double ignored = 0.0;
  if (fields == 4) {
    if (auto e = p.finite(t[4], "timestamp", &ignored)) return *e;
  } else if (fields == 5) {
    if (auto e = p.finite(t[3], "ipc_timestamp", &ignored)) return *e;
    if (auto e = p.finite(t[5], "logger_timestamp", &ignored)) return *e;
  }
  // The reader uses this one; catching a bad value here keeps the reader free of parsing.
  if (t[1] == "robot_frontlaser_offset") {
    if (auto e = p.finite(t[2], "robot_frontlaser_offset value", &ignored)) return *e;
  }
  return CarmenLine{CarmenParam{std::string(t[1]), std::string(t[2])}};
}

Expected<CarmenLine> ParseOdom(const FieldParser& p, const std::vector<std::string_view>& t) {
  if (t.size() != 10)
    return p.error(
        ErrorKind::kInconsistent,
        FieldCountMessage(t.size() - 1, "9 fields (x y theta tv rv accel ipc_timestamp hostname logger_timestamp)"));
  CarmenOdom odom;
  if (auto e = p.pose(t, 1, "pose", &odom.pose)) return *e;
  if (auto e = p.finite(t[4], "tv", &odom.tv_mps)) return *e;
  if (auto e = p.finite(t[5], "rv", &odom.rv_radps)) return *e;
  if (auto e = p.finite(t[6], "accel", &odom.accel_mps2)) return *e;
  if (auto e = p.trailer(t, 7, &odom.ipc_stamp)) return *e;
  return CarmenLine{std::move(odom)};
}

// Reads a declared count at t[at] and checks that the line has room for it plus `after`
// more fields, so nothing is allocated for counts the line cannot back up.
std::optional<Error> DeclaredCount(const FieldParser& p, const std::vector<std::string_view>& t, size_t at,
                                   const std::string& what, int64_t min_count, size_t after, int64_t* count) {
  if (auto e = p.integer(t[at], what + " count", count)) return e;
  if (*count < min_count || *count > kCarmenMaxBeamCount)
    return p.error(ErrorKind::kOutOfRange, "declares " + std::to_string(*count) + " " + what + "; accepted " +
                                               std::to_string(min_count) + ".." + std::to_string(kCarmenMaxBeamCount));
  const size_t follow = t.size() - at - 1;
  const size_t need = static_cast<size_t>(*count) + after;
  if (follow < need)
    return p.error(ErrorKind::kInconsistent, "declares " + std::to_string(*count) + " " + what + " but " +
                                                 std::to_string(follow) + " fields follow (need " +
                                                 std::to_string(need) + ")");
  return std::nullopt;
}

std::optional<Error> NoExtraFields(const FieldParser& p, size_t got, size_t expected) {
  if (got == expected) return std::nullopt;
  return p.error(ErrorKind::kInconsistent, "has " + std::to_string(got - expected) + " extra field(s) after " +
                                               "logger_timestamp (" + std::to_string(got) + " fields, expected " +
                                               std::to_string(expected) + ")");
}

std::optional<Error> Ranges(const FieldParser& p, const std::vector<std::string_view>& t, size_t at, int64_t count,
                            std::vector<double>* out) {
  out->resize(static_cast<size_t>(count));
  for (size_t i = 0; i < out->size(); ++i)
    if (auto e = p.range(t[at + i], i, &(*out)[i])) return e;
  return std::nullopt;
}

Expected<CarmenLine> ParseFlaser(const FieldParser& p, const std::vector<std::string_view>& t) {
  if (t.size() < 2) return p.error(ErrorKind::kInconsistent, "has no range count");
  constexpr size_t kAfterRanges = 9;  // x y theta odom_x odom_y odom_theta ipc host logger
  int64_t n = 0;
  if (auto e = DeclaredCount(p, t, 1, "ranges", 2, kAfterRanges, &n)) return *e;
  if (auto e = NoExtraFields(p, t.size(), 2 + static_cast<size_t>(n) + kAfterRanges)) return *e;
  CarmenFlaser f;
  if (auto e = Ranges(p, t, 2, n, &f.ranges_m)) return *e;
  const size_t at = 2 + static_cast<size_t>(n);
  if (auto e = p.pose(t, at, "pose", &f.robot_pose)) return *e;
  if (auto e = p.pose(t, at + 3, "odom pose", &f.odom_pose)) return *e;
  if (auto e = p.trailer(t, at + 6, &f.ipc_stamp)) return *e;
  return CarmenLine{std::move(f)};
}

Expected<CarmenLine> ParseRobotLaser(const FieldParser& p, const std::vector<std::string_view>& t) {
  constexpr size_t kHeader = 8;  // laser_type .. num_readings, after the record type
  if (t.size() < 1 + kHeader)
    return p.error(ErrorKind::kInconsistent, FieldCountMessage(t.size() - 1, "at least 8 header fields"));
  CarmenRobotLaser r;
  int64_t integer = 0;
  if (auto e = p.integer(t[1], "laser_type", &integer)) return *e;
  r.laser_type =
      static_cast<int>(std::clamp<int64_t>(integer, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
  double start = 0.0, resolution = 0.0;
  if (auto e = p.finite(t[2], "start_angle", &start)) return *e;
  if (auto e = p.finite(t[3], "field_of_view", &r.field_of_view_rad)) return *e;
  if (auto e = p.finite(t[4], "angular_resolution", &resolution)) return *e;
  if (auto e = p.finite(t[5], "maximum_range", &r.maximum_range_m)) return *e;
  if (auto e = p.finite(t[6], "accuracy", &r.accuracy_m)) return *e;
  if (auto e = p.integer(t[7], "remission_mode", &integer)) return *e;
  r.remission_mode =
      static_cast<int>(std::clamp<int64_t>(integer, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));

  int64_t n = 0;
  if (auto e = DeclaredCount(p, t, 8, "ranges", 1, 1, &n)) return *e;  // then num_remissions
  const size_t rem_at = 9 + static_cast<size_t>(n);
  constexpr size_t kAfterRemissions = 14;  // laser pose, robot pose, tv rv fwd side turn, ipc host logger
  int64_t k = 0;
  if (auto e = p.integer(t[rem_at], "remission count", &k)) return *e;
  if (k < 0 || k > kCarmenMaxBeamCount)
    return p.error(ErrorKind::kOutOfRange,
                   "declares " + std::to_string(k) + " remissions; accepted 0.." + std::to_string(kCarmenMaxBeamCount));
  // Both counts are known now, so one message can say what the line should have held.
  const size_t expected = rem_at + 1 + static_cast<size_t>(k) + kAfterRemissions;
  if (t.size() != expected)
    return p.error(ErrorKind::kInconsistent,
                   "declares " + std::to_string(n) + " ranges and " + std::to_string(k) + " remissions, which needs " +
                       std::to_string(expected) + " fields, got " + std::to_string(t.size()) +
                       (t.size() > expected ? " (" + std::to_string(t.size() - expected) + " extra)" : ""));

  if (auto e = Ranges(p, t, 9, n, &r.ranges_m)) return *e;
  r.remissions.resize(static_cast<size_t>(k));
  for (size_t i = 0; i < r.remissions.size(); ++i)
    if (auto e = p.finite(t[rem_at + 1 + i], "remission " + std::to_string(i), &r.remissions[i])) return *e;
  size_t at = rem_at + 1 + static_cast<size_t>(k);
  if (auto e = p.pose(t, at, "laser pose", &r.laser_pose)) return *e;
  if (auto e = p.pose(t, at + 3, "robot pose", &r.robot_pose)) return *e;
  at += 6;
  if (auto e = p.finite(t[at], "laser_tv", &r.laser_tv_mps)) return *e;
  if (auto e = p.finite(t[at + 1], "laser_rv", &r.laser_rv_radps)) return *e;
  if (auto e = p.finite(t[at + 2], "forward_safety_dist", &r.forward_safety_dist_m)) return *e;
  if (auto e = p.finite(t[at + 3], "side_safety_dist", &r.side_safety_dist_m)) return *e;
  if (auto e = p.finite(t[at + 4], "turn_axis", &r.turn_axis_m)) return *e;
  if (auto e = p.trailer(t, at + 5, &r.ipc_stamp)) return *e;

  r.geometry.first_angle_rad = start;
  r.geometry.angle_increment_rad = resolution;
  r.geometry.beam_count = static_cast<int>(n);
  r.geometry.beam_aperture_rad = std::abs(resolution);
  if (Status s = r.geometry.validate(); !s.ok())
    return p.error(ErrorKind::kOutOfRange, "geometry: " + s.error().message);
  return CarmenLine{std::move(r)};
}

Expected<CarmenLine> ParseNeff(const FieldParser& p, const std::vector<std::string_view>& t) {
  // "NEFF value" in most logs, "NEFF value ipc_ts host logger_ts" in mit-csail.
  if (t.size() != 2 && t.size() != 5)
    return p.error(ErrorKind::kInconsistent,
                   FieldCountMessage(t.size() - 1, "1 or 4 fields (value [ipc_timestamp hostname logger_timestamp])"));
  CarmenNeff neff;
  if (auto e = p.finite(t[1], "value", &neff.value)) return *e;
  if (t.size() == 5) {
    CarmenStamp ignored;
    if (auto e = p.trailer(t, 2, &ignored)) return *e;
  }
  return CarmenLine{neff};
}

// --- Scan assembly helpers -----------------------------------------------------------

// Ranges are finite and >= 0 but may exceed float's range (a fuzzed 1e300); converting
// those directly is undefined behaviour.
float ToFloat(double v) {
  return static_cast<float>(std::min(v, static_cast<double>(std::numeric_limits<float>::max())));
}

bool IsKnownNoReturnCode(double r) {
  return r >= kCarmenSickOverflowMinM || r == kCarmenAcesNoReturnM ||
         (r >= kCarmen51BandMinM && r <= kCarmen51BandMaxM);
}

BeamGeometry FlaserGeometry(int n) {
  // CARMEN readlog: odd counts span the closed half-plane, even ones stop one step short.
  const double step = (n % 2 == 1) ? M_PI / (n - 1) : M_PI / n;
  BeamGeometry g;
  g.first_angle_rad = -M_PI / 2.0;
  g.angle_increment_rad = step;
  g.beam_count = n;
  g.beam_aperture_rad = step;
  return g;
}

}  // namespace

// --- Options -------------------------------------------------------------------------

Status CarmenReaderOptions::validate() const {
  if (no_return_rule != NoReturnRule::kKnownCodes && no_return_rule != NoReturnRule::kAtOrAbove)
    return MakeError(ErrorKind::kInvalidArgument, "no_return_rule is not a NoReturnRule value");
  if (!std::isfinite(no_return_at_or_above_m) || !(no_return_at_or_above_m > 0.0) || no_return_at_or_above_m > 1e4)
    return MakeError(ErrorKind::kInvalidArgument,
                     "no_return_at_or_above_m must be in ]0, 10000] m, got " + std::to_string(no_return_at_or_above_m));
  if (!std::isfinite(nominal_scan_period_s) || !(nominal_scan_period_s > 0.0) || nominal_scan_period_s > 3600.0)
    return MakeError(ErrorKind::kInvalidArgument,
                     "nominal_scan_period_s must be in ]0, 3600] s, got " + std::to_string(nominal_scan_period_s));
  if (!std::isfinite(max_stamp_step_s) || !(max_stamp_step_s > 0.0) || max_stamp_step_s > 1e9)
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_stamp_step_s must be in ]0, 1e9] s, got " + std::to_string(max_stamp_step_s));
  if (max_line_bytes < 256 || max_line_bytes > (int64_t{64} << 20))
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_line_bytes must be in 256..67108864, got " + std::to_string(max_line_bytes));
  return OkStatus();
}

const char* ToString(CarmenStampIssue issue) {
  switch (issue) {
    case CarmenStampIssue::kNone: return "none";
    case CarmenStampIssue::kNotPositive: return "not positive";
    case CarmenStampIssue::kTooCoarse: return "too coarse";
    case CarmenStampIssue::kBeyondMax: return "beyond 2^32 s";
    case CarmenStampIssue::kNotAfterPrevious: return "not after the previous scan";
    case CarmenStampIssue::kStepTooLarge: return "too far after the previous scan";
  }
  return "unknown";
}

// --- Line parser ---------------------------------------------------------------------

Expected<CarmenLine> ParseCarmenLine(std::string_view line, const CarmenParseContext& ctx) {
  size_t first = 0;
  while (first < line.size() && IsSpace(line[first])) ++first;
  if (first == line.size()) return CarmenLine{CarmenBlank{}};
  if (line[first] == '#') return CarmenLine{CarmenComment{line.substr(first + 1)}};

  const std::vector<std::string_view> t = Tokenize(line);
  const std::string_view type = t[0];
  if (!IsRecordType(type))
    return MakeError(ErrorKind::kParse, "line " + std::to_string(ctx.line_number) +
                                            ": not a CARMEN record (starts with " + Quote(type) + ")");
  const FieldParser p(ctx.line_number, type);
  if (type == "FLASER") return ParseFlaser(p, t);
  if (type == "ROBOTLASER1") return ParseRobotLaser(p, t);
  if (type == "ODOM") return ParseOdom(p, t);
  if (type == "PARAM") return ParseParam(p, t);
  if (type == "NEFF") return ParseNeff(p, t);
  return CarmenLine{CarmenUnknown{type}};
}

// --- Reader --------------------------------------------------------------------------

void CarmenLogReader::GzCloser::operator()(gzFile_s* file) const {
  if (file != nullptr) gzclose(file);
}

CarmenLogReader::CarmenLogReader(std::string path, CarmenReaderOptions options, gzFile_s* file)
    : path_(std::move(path)), options_(options), file_(file), buffer_(kReadChunkBytes) {}

CarmenLogReader::CarmenLogReader(CarmenLogReader&&) noexcept = default;
CarmenLogReader& CarmenLogReader::operator=(CarmenLogReader&&) noexcept = default;
CarmenLogReader::~CarmenLogReader() = default;

Expected<CarmenLogReader> CarmenLogReader::Open(const std::string& path, CarmenReaderOptions options) {
  if (Status s = options.validate(); !s.ok()) return s.error();
  errno = 0;
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) {
    const int err = errno;
    return MakeError(ErrorKind::kIo,
                     "cannot open CARMEN log '" + path + "': " + (err != 0 ? std::strerror(err) : "out of memory"));
  }
  CarmenLogReader reader(path, options, file);
  // Read the first chunk now so that unreadable inputs (a directory, a broken gzip
  // header) fail here rather than looking like an empty log.
  if (!reader.refill() && reader.read_error_) return MakeError(ErrorKind::kIo, reader.read_error_->message);
  return reader;
}

bool CarmenLogReader::refill() {
  if (input_done_) return false;
  const int got = gzread(file_.get(), buffer_.data(), static_cast<unsigned>(buffer_.size()));
  if (got > 0) {
    buffer_pos_ = 0;
    buffer_end_ = static_cast<size_t>(got);
    return true;
  }
  input_done_ = true;
  buffer_pos_ = buffer_end_ = 0;
  int zerr = Z_OK;
  const char* zmsg = gzerror(file_.get(), &zerr);
  if (got < 0 || (zerr != Z_OK && zerr != Z_STREAM_END)) {
    const std::string why = zerr == Z_ERRNO ? std::strerror(errno) : (zmsg != nullptr ? zmsg : "unknown zlib error");
    read_error_ = MakeError(
        ErrorKind::kIo, "reading CARMEN log '" + path_ + "' after line " + std::to_string(line_number_) + ": " + why);
  }
  return false;
}

CarmenLogReader::LineStatus CarmenLogReader::readLine() {
  line_.clear();
  bool too_long = false;
  bool any = false;
  const auto limit = static_cast<size_t>(options_.max_line_bytes);
  for (;;) {
    if (buffer_pos_ == buffer_end_ && !refill()) {
      if (!any) return LineStatus::kEnd;
      break;  // last line without '\n'
    }
    any = true;
    const char* begin = buffer_.data() + buffer_pos_;
    const size_t avail = buffer_end_ - buffer_pos_;
    const void* nl = std::memchr(begin, '\n', avail);
    const size_t take = nl != nullptr ? static_cast<size_t>(static_cast<const char*>(nl) - begin) : avail;
    // Past the limit the rest of the line is dropped, so memory stays bounded.
    if (!too_long) {
      if (line_.size() + take > limit) {
        too_long = true;
        line_.clear();
      } else {
        line_.append(begin, take);
      }
    }
    buffer_pos_ += take;
    if (nl != nullptr) {
      ++buffer_pos_;
      break;
    }
  }
  ++line_number_;
  ++stats_.lines;
  return too_long ? LineStatus::kTooLong : LineStatus::kLine;
}

void CarmenLogReader::recordError(Error error) {
  ++stats_.malformed;
  if (errors_.size() < kMaxKeptErrors) errors_.push_back(CarmenLineError{line_number_, std::move(error)});
}

CarmenScan CarmenLogReader::makeScan(const std::vector<double>& ranges_m, const BeamGeometry& geometry,
                                     const Pose2& T_world_vehicle, const Pose2& T_vehicle_sensor,
                                     const CarmenStamp& stamp, std::optional<double> declared_max_range_m,
                                     CarmenLaserRecord record) {
  CarmenScan out;
  out.line_number = line_number_;
  out.record = record;
  out.recorded_stamp_s = stamp.value_s;

  LaserScan& scan = out.scan;
  scan.geometry = geometry;
  scan.T_world_vehicle = T_world_vehicle;
  scan.T_vehicle_sensor = T_vehicle_sensor;

  // No-return classification on the text's doubles, so exact codes (50.0) compare exactly.
  const bool at_or_above = options_.no_return_rule == NoReturnRule::kAtOrAbove;
  std::vector<bool> no_return(ranges_m.size());
  std::optional<float> largest_code;
  float largest_valid = -1.0f;
  for (size_t i = 0; i < ranges_m.size(); ++i) {
    const double r = ranges_m[i];
    const bool nr = (at_or_above ? r >= options_.no_return_at_or_above_m : IsKnownNoReturnCode(r)) ||
                    (declared_max_range_m && r >= *declared_max_range_m);
    no_return[i] = nr;
    if (nr) {
      largest_code = std::max(largest_code.value_or(0.0f), ToFloat(r));
    } else {
      largest_valid = std::max(largest_valid, ToFloat(r));
    }
  }
  float max_range = 0.0f;
  if (declared_max_range_m) {
    max_range = std::max(ToFloat(*declared_max_range_m), largest_code.value_or(0.0f));
  } else if (at_or_above) {
    max_range = ToFloat(options_.no_return_at_or_above_m);
  } else {
    if (largest_code) log_no_return_code_m_ = *largest_code;
    max_range = log_no_return_code_m_;
  }
  if (!(largest_valid < max_range)) max_range = std::nextafter(largest_valid, std::numeric_limits<float>::infinity());

  scan.max_range_m = static_cast<double>(max_range);
  scan.ranges_m.resize(ranges_m.size());
  for (size_t i = 0; i < ranges_m.size(); ++i) {
    scan.ranges_m[i] = no_return[i] ? max_range : ToFloat(ranges_m[i]);
    out.no_return_count += no_return[i] ? 1 : 0;
  }

  CarmenStampIssue issue = CarmenStampIssue::kNone;
  if (!(stamp.value_s > 0.0)) {
    issue = CarmenStampIssue::kNotPositive;
  } else if (stamp.value_s >= kCarmenMaxStampS) {
    issue = CarmenStampIssue::kBeyondMax;
  } else if (stamp.resolution_exp10 > kCarmenCoarsestStampResolutionExp10) {
    issue = CarmenStampIssue::kTooCoarse;
  } else if (previous_stamp_s_ && !(stamp.value_s > *previous_stamp_s_)) {
    issue = CarmenStampIssue::kNotAfterPrevious;
  } else if (previous_stamp_s_ && stamp.value_s - *previous_stamp_s_ > options_.max_stamp_step_s) {
    issue = CarmenStampIssue::kStepTooLarge;
  }
  out.stamp_issue = issue;
  if (issue == CarmenStampIssue::kNone) {
    scan.stamp_s = stamp.value_s;
    out.stamp_source = StampSource::kRecorded;
  } else {
    scan.stamp_s = previous_stamp_s_ ? *previous_stamp_s_ + options_.nominal_scan_period_s : 0.0;
    out.stamp_source = StampSource::kSynthesised;
    ++stats_.stamps_synthesised;
  }
  previous_stamp_s_ = scan.stamp_s;
  ++stats_.scans;
  return out;
}

std::optional<CarmenScan> CarmenLogReader::nextScan() {
  for (;;) {
    const LineStatus status = readLine();
    if (status == LineStatus::kEnd) return std::nullopt;
    if (status == LineStatus::kTooLong) {
      recordError(MakeError(ErrorKind::kOutOfRange, "line " + std::to_string(line_number_) + ": longer than " +
                                                        std::to_string(options_.max_line_bytes) + " bytes"));
      continue;
    }
    Expected<CarmenLine> parsed = ParseCarmenLine(line_, CarmenParseContext{line_number_});
    if (!parsed.ok()) {
      recordError(parsed.error());
      continue;
    }
    CarmenLine& rec = *parsed;
    if (std::holds_alternative<CarmenBlank>(rec)) {
      ++stats_.blank;
    } else if (std::holds_alternative<CarmenComment>(rec)) {
      ++stats_.comments;
    } else if (auto* param = std::get_if<CarmenParam>(&rec)) {
      ++stats_.params;
      if (param->name == "robot_frontlaser_offset") {
        // The parser has checked the value is a finite number.
        std::from_chars(param->value.data() + (param->value[0] == '+' ? 1 : 0),
                        param->value.data() + param->value.size(), frontlaser_offset_m_);
      }
    } else if (std::holds_alternative<CarmenOdom>(rec)) {
      ++stats_.odom;
    } else if (std::holds_alternative<CarmenNeff>(rec)) {
      ++stats_.neff;
    } else if (std::holds_alternative<CarmenUnknown>(rec)) {
      ++stats_.skipped_unknown;
    } else if (auto* f = std::get_if<CarmenFlaser>(&rec)) {
      const BeamGeometry geometry = FlaserGeometry(static_cast<int>(f->ranges_m.size()));
      return makeScan(f->ranges_m, geometry, f->robot_pose, Pose2{frontlaser_offset_m_, 0.0, 0.0}, f->ipc_stamp,
                      std::nullopt, CarmenLaserRecord::kFlaser);
    } else if (auto* r = std::get_if<CarmenRobotLaser>(&rec)) {
      const Pose2 T_vehicle_sensor = r->robot_pose.inverse() * r->laser_pose;
      // Some writers leave maximum_range 0 when unknown; then the options' rule alone applies.
      const std::optional<double> declared =
          r->maximum_range_m > 0.0 ? std::optional<double>(r->maximum_range_m) : std::nullopt;
      return makeScan(r->ranges_m, r->geometry, r->robot_pose, T_vehicle_sensor, r->ipc_stamp, declared,
                      CarmenLaserRecord::kRobotLaser1);
    }
  }
}

}  // namespace tessera
