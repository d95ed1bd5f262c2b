#include "components/CarmenLogReader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include "components/CarmenNoReturnSentinel.h"

namespace tessera {
namespace {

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

std::string Metres(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g m", v);
  return text;
}

// The detection read of CarmenLogReader::Open: the first options.no_return_detect_scans
// scans of the log through a stream of its own, malformed lines skipped.
Expected<std::optional<double>> DetectNoReturnCode(const std::string& path, const CarmenReaderOptions& options,
                                                   std::stop_token stop) {
  auto input = GzipLineStream::Open(path, "CARMEN log", static_cast<size_t>(options.max_line_bytes));
  if (!input) return input.error();
  input->endAfterBytes(options.no_return_detect_max_bytes);
  CarmenNoReturnSentinel sentinel;
  std::vector<double> kept;
  while (sentinel.scans() < options.no_return_detect_scans) {
    const GzipLineStream::LineStatus status = input->readLine(stop);
    if (status == GzipLineStream::LineStatus::kStopped) return std::optional<double>();
    if (status == GzipLineStream::LineStatus::kEnd) break;
    if (status != GzipLineStream::LineStatus::kLine) continue;
    Expected<CarmenLine> parsed = ParseCarmenLine(input->line(), CarmenParseContext{input->lineNumber()});
    if (!parsed.ok()) continue;
    const std::vector<double>* ranges = nullptr;
    if (auto* f = std::get_if<CarmenFlaser>(&*parsed)) ranges = &f->ranges_m;
    if (auto* r = std::get_if<CarmenRobotLaser>(&*parsed)) ranges = &r->ranges_m;
    if (ranges == nullptr) continue;
    kept.clear();
    for (double v : *ranges)
      if (v <= options.max_reading_m) kept.push_back(v);  // bad beams say nothing of the code
    sentinel.addScan(kept);
  }
  return sentinel.decide(&IsKnownNoReturnCode);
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
  if (!std::isfinite(max_reading_m) || !(max_reading_m > 0.0) || !(max_reading_m < 1e4))
    return MakeError(ErrorKind::kInvalidArgument,
                     "max_reading_m must be in ]0, 10000[ m, got " + std::to_string(max_reading_m));
  if (no_return_detect_scans < 0 || no_return_detect_scans > 1000000)
    return MakeError(ErrorKind::kInvalidArgument,
                     "no_return_detect_scans must be in 0..1000000, got " + std::to_string(no_return_detect_scans));
  if (no_return_detect_max_bytes < 1 || no_return_detect_max_bytes > (int64_t{1} << 40))
    return MakeError(ErrorKind::kInvalidArgument, "no_return_detect_max_bytes must be in 1..2^40, got " +
                                                      std::to_string(no_return_detect_max_bytes));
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

// --- Reader --------------------------------------------------------------------------

CarmenLogReader::CarmenLogReader(CarmenReaderOptions options, GzipLineStream input)
    : options_(options), input_(std::move(input)) {}

CarmenLogReader::CarmenLogReader(CarmenLogReader&&) noexcept = default;
CarmenLogReader& CarmenLogReader::operator=(CarmenLogReader&&) noexcept = default;
CarmenLogReader::~CarmenLogReader() = default;

Expected<CarmenLogReader> CarmenLogReader::Open(const std::string& path, CarmenReaderOptions options,
                                                std::stop_token stop) {
  if (Status s = options.validate(); !s.ok()) return s.error();
  auto input = GzipLineStream::Open(path, "CARMEN log", static_cast<size_t>(options.max_line_bytes));
  if (!input) return input.error();
  CarmenLogReader reader(options, std::move(*input));
  if (options.no_return_rule == NoReturnRule::kKnownCodes && options.no_return_detect_scans > 0) {
    auto code = DetectNoReturnCode(path, options, stop);
    if (!code) return code.error();
    reader.detected_code_m_ = *code;
    if (*code) reader.log_no_return_code_m_ = ToFloat(**code);
  }
  return reader;
}

void CarmenLogReader::recordError(Error error) {
  ++stats_.malformed;
  recordNote(std::move(error));
}

void CarmenLogReader::recordNote(Error error) {
  if (errors_.size() < kMaxKeptErrors) errors_.push_back(CarmenLineError{input_.lineNumber(), std::move(error)});
}

CarmenScan CarmenLogReader::makeScan(const std::vector<double>& ranges_m, const BeamGeometry& geometry,
                                     const Pose2& T_world_vehicle, const Pose2& T_vehicle_sensor,
                                     const CarmenStamp& stamp, std::optional<double> declared_max_range_m,
                                     CarmenLaserRecord record) {
  CarmenScan out;
  out.line_number = input_.lineNumber();
  out.record = record;
  out.recorded_stamp_s = stamp.value_s;

  LaserScan& scan = out.scan;
  scan.geometry = geometry;
  scan.T_world_vehicle = T_world_vehicle;
  scan.T_vehicle_sensor = T_vehicle_sensor;

  // No-return classification on the text's doubles, so exact codes (50.0) compare exactly.
  const bool at_or_above = options_.no_return_rule == NoReturnRule::kAtOrAbove;
  const double ceiling_m = options_.max_reading_m;
  // A declared maximum above the ceiling (a corrupt header) is not measurable either.
  if (declared_max_range_m) declared_max_range_m = std::min(*declared_max_range_m, ceiling_m);
  std::vector<bool> no_return(ranges_m.size()), bad(ranges_m.size());
  std::optional<size_t> first_bad;
  std::optional<float> largest_code;
  float largest_valid = -1.0f;
  for (size_t i = 0; i < ranges_m.size(); ++i) {
    const double r = ranges_m[i];
    if (r > ceiling_m) {
      bad[i] = true;
      ++out.bad_beam_count;
      if (!first_bad) first_bad = i;
      continue;
    }
    const bool by_rule = at_or_above ? r >= options_.no_return_at_or_above_m : IsKnownNoReturnCode(r);
    const bool by_declared = declared_max_range_m && r >= *declared_max_range_m;
    // Exactly the code: a false detection can cost the readings equal to it, never farther ones.
    const bool by_detected = !at_or_above && detected_code_m_ && r == *detected_code_m_;
    const bool nr = by_rule || by_declared || by_detected;
    if (nr && !by_rule && !by_declared) ++stats_.no_return_sentinel;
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
    scan.ranges_m[i] =
        bad[i] ? std::numeric_limits<float>::quiet_NaN() : (no_return[i] ? max_range : ToFloat(ranges_m[i]));
    out.no_return_count += no_return[i] ? 1 : 0;
  }
  if (first_bad) {
    stats_.bad_beams += out.bad_beam_count;
    recordNote(MakeError(ErrorKind::kOutOfRange,
                         "line " + std::to_string(out.line_number) + ": " +
                             (record == CarmenLaserRecord::kFlaser ? "FLASER " : "ROBOTLASER1 ") +
                             std::to_string(out.bad_beam_count) + " reading(s) above the sensor's " +
                             Metres(ceiling_m) + " (first: range " + std::to_string(*first_bad) + " = " +
                             Metres(ranges_m[*first_bad]) + "): left unknown, the rest of the scan is used"));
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

std::optional<CarmenScan> CarmenLogReader::nextScan(std::stop_token stop) {
  for (;;) {
    const GzipLineStream::LineStatus status = input_.readLine(stop);
    if (status == GzipLineStream::LineStatus::kStopped) {
      stopped_ = true;
      return std::nullopt;
    }
    if (status == GzipLineStream::LineStatus::kEnd) return std::nullopt;
    ++stats_.lines;
    if (status == GzipLineStream::LineStatus::kTooLong) {
      recordError(MakeError(ErrorKind::kOutOfRange, "line " + std::to_string(input_.lineNumber()) + ": longer than " +
                                                        std::to_string(options_.max_line_bytes) + " bytes"));
      continue;
    }
    Expected<CarmenLine> parsed = ParseCarmenLine(input_.line(), CarmenParseContext{input_.lineNumber()});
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
