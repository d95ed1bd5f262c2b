#pragma once
// Reader for CARMEN 2D laser logs (the Radish/Freiburg *.log and *.log.gz files in
// shared/data, README §1). Two layers:
//   - ParseCarmenLine (components/CarmenLine.h): a pure parser, one text line to one
//     record or an Error naming the line and what is wrong.
//   - CarmenLogReader: streams a file (plain or gzipped: components/GzipLineStream.h),
//     keeps the state that spans lines (laser offset PARAM, previous stamp, the log's
//     no-return code) and turns FLASER / ROBOTLASER1 records into LaserScans. Malformed
//     lines are skipped and counted rather than ending the read, because real logs
//     carry the odd bad line.
//
// Conventions resolved here so that consumers need not know the logs' quirks:
//   - Beam geometry (FLASER, CARMEN readlog): beams run counter-clockwise from -pi/2.
//     Odd n: 180 deg field of view, step pi/(n-1) (181 -> 1 deg, 361 -> 0.5 deg).
//     Even n: step pi/n (180 -> -90..+89 deg, 360 -> -90..+89.5 deg).
//     beam_aperture_rad = step. ROBOTLASER1 carries its own start angle and step.
//   - Poses: FLASER x y theta -> T_world_vehicle; T_vehicle_sensor = (offset, 0, 0) with
//     offset from the most recent PARAM robot_frontlaser_offset (0 before any).
//     ROBOTLASER1: T_world_vehicle = robot pose, T_vehicle_sensor = robot^-1 * laser.
//   - No return: see NoReturnRule, the detected code (components/CarmenNoReturnSentinel.h)
//     and the max_range_m rule on CarmenLogReader::nextScan.
//   - Bad beams: a reading above what the sensor can measure (max_reading_m) is left
//     unknown (NaN), counted in
//     stats().bad_beams and reported with its line; the rest of the scan is used.
//   - Stamps: see StampSource and the stamp rule on CarmenLogReader::nextScan.
#include <cstdint>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "components/CarmenLine.h"
#include "components/GzipLineStream.h"
#include "components/LaserScan.h"
#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera {

// --- Known no-return codes of the shared logs (README §1 "No-return values") -------------
// SICK 8191 cm overflow, written as 81.91 or 81.83 (and never a real return above 81.80).
inline constexpr double kCarmenSickOverflowMinM = 81.80;
// ACES logs write exactly 50.0 m.
inline constexpr double kCarmenAcesNoReturnM = 50.0;
// Edmonton, FHW and Infinite Corridor write a code between 51.05 and 51.16 m (it wanders
// with the laser's settings). The band starts at 51.00 rather than 51.09 because FHW
// (607 readings of 51.05) and Infinite Corridor (3,720 of 51.06) mostly use codes below
// 51.09. Cost of one rule for all logs: fr-campus, whose laser reaches 81 m, has 373 real
// returns in this band and 26 at exactly 50.0 (of 722,880); use kAtOrAbove 81.80 there.
inline constexpr double kCarmen51BandMinM = 51.00;
inline constexpr double kCarmen51BandMaxM = 51.26;
// max_range_m of a scan before the log has shown any no-return code.
inline constexpr double kCarmenDefaultMaxRangeM = 81.91;
// Default CarmenReaderOptions::max_reading_m: above every code and every real return
// of the 2D lasers these logs come from (SICK 81.91 m, saturated 16-bit millimetre
// counters 65.535 m), far below a corrupt field's 9,999 m.
inline constexpr double kCarmenDefaultMaxReadingM = 100.0;

// A recorded stamp whose text carries a resolution coarser than 10^this seconds is unusable.
inline constexpr int kCarmenCoarsestStampResolutionExp10 = -2;  // 0.01 s
// Recorded stamps at or above 2^32 s (year 2106) are unusable: no shared log is that
// late, and it is where a wrapped unsigned 32-bit clock lands (Infinite Corridor writes
// 4.29497e+09 for most of its scans).
inline constexpr double kCarmenMaxStampS = 4294967296.0;

enum class NoReturnRule {
  // >= kCarmenSickOverflowMinM, == kCarmenAcesNoReturnM, in the 51 m band, or >= the
  // log's detected no-return code exactly (components/CarmenNoReturnSentinel.h)
  kKnownCodes,
  kAtOrAbove,  // >= CarmenReaderOptions::no_return_at_or_above_m; no detection
};

struct CarmenReaderOptions {
  NoReturnRule no_return_rule = NoReturnRule::kKnownCodes;
  double no_return_at_or_above_m = 81.80;     // used by NoReturnRule::kAtOrAbove only
  double nominal_scan_period_s = 0.2;         // step between synthesised stamps
  int64_t max_line_bytes = int64_t{1} << 20;  // longer lines are reported malformed
  // Readings above this are beyond what the sensor can measure: bad beams, left
  // unknown. In ]0, 10000[ m (the model's limit).
  double max_reading_m = kCarmenDefaultMaxReadingM;
  // kKnownCodes: the log's own no-return code is detected over its first this many
  // scans, read once at Open before the replay starts; 0: no detection.
  int64_t no_return_detect_scans = 1000;
  // ... and over at most this many bytes of the log's text, so that a log whose first
  // line is endless (a sparse file of zeros) is not read to its end before the replay
  // starts. Far above what the first no_return_detect_scans scans of a real log take.
  int64_t no_return_detect_max_bytes = int64_t{64} << 20;
  // A recorded stamp more than this after the previous scan's is not trusted (a clock
  // jump or a corrupt field): the scan gets a synthesised stamp instead, so one bad
  // stamp cannot push every later (good) stamp "into the past". The largest real gap
  // between consecutive scans in the shared logs is 229 s (fhw).
  double max_stamp_step_s = 3600.0;

  Status validate() const;
};

// --- Scans -------------------------------------------------------------------------

enum class StampSource {
  kRecorded,     // stamp_s is the line's ipc timestamp
  kSynthesised,  // the recorded one was unusable; stamp_s = previous + nominal period
};

// Why a recorded stamp was not used (StampSource::kSynthesised); kNone when it was.
enum class CarmenStampIssue {
  kNone,
  kNotPositive,       // <= 0 (several logs write 0 or negative stamps)
  kTooCoarse,         // text resolution coarser than 10^kCarmenCoarsestStampResolutionExp10 s
  kBeyondMax,         // >= kCarmenMaxStampS: far in the future
  kNotAfterPrevious,  // not after the previous scan's stamp: duplicate, out of order or far in the past
  kStepTooLarge,      // more than max_stamp_step_s after the previous scan's stamp
};
const char* ToString(CarmenStampIssue issue);

enum class CarmenLaserRecord { kFlaser, kRobotLaser1 };

struct CarmenScan {
  LaserScan scan;
  int64_t line_number = 0;
  StampSource stamp_source = StampSource::kRecorded;
  CarmenStampIssue stamp_issue = CarmenStampIssue::kNone;  // why it was synthesised
  double recorded_stamp_s = 0.0;  // the ipc timestamp as written, usable or not
  CarmenLaserRecord record = CarmenLaserRecord::kFlaser;
  int no_return_count = 0;  // readings set to max_range_m
  int bad_beam_count = 0;   // readings above what the sensor measures, set to NaN
};

struct CarmenStats {
  int64_t lines = 0;
  int64_t blank = 0;
  int64_t comments = 0;
  int64_t params = 0;
  int64_t odom = 0;
  int64_t neff = 0;
  int64_t scans = 0;  // FLASER + ROBOTLASER1 returned by nextScan
  int64_t skipped_unknown = 0;
  int64_t malformed = 0;
  int64_t stamps_synthesised = 0;
  int64_t bad_beams = 0;           // readings left unknown (CarmenScan::bad_beam_count)
  int64_t no_return_sentinel = 0;  // readings made no return by the detected code only
};

// A malformed line, or a scan's bad beams (those count in stats().bad_beams, not in
// malformed: the scan is kept).
struct CarmenLineError {
  int64_t line_number = 0;
  Error error;  // message starts "line N: "
};

class CarmenLogReader {
 public:
  // At most this many line errors are kept; stats() counts all of them.
  static constexpr size_t kMaxKeptErrors = 100;

  // Opens a plain or gzipped log (zlib reads both) and, by NoReturnRule::kKnownCodes,
  // reads its first no_return_detect_scans scans once to detect its no-return code.
  // `stop` ends the detection read early (the reader then has no detected code, and
  // nextScan with the same token returns nothing). Errors: kInvalidArgument (options),
  // kIo (missing or unreadable file, or not a regular file; the message names the path).
  static Expected<CarmenLogReader> Open(const std::string& path, CarmenReaderOptions options = {},
                                        std::stop_token stop = {});

  // A moved-from reader may only be destroyed or assigned to.
  CarmenLogReader(CarmenLogReader&&) noexcept;
  CarmenLogReader& operator=(CarmenLogReader&&) noexcept;
  CarmenLogReader(const CarmenLogReader&) = delete;
  CarmenLogReader& operator=(const CarmenLogReader&) = delete;
  ~CarmenLogReader();

  // The next FLASER or ROBOTLASER1 scan; std::nullopt at the end of the input, or when
  // reading failed (then readError() says why). Other records update the state and the
  // counters; malformed lines are counted, kept in errors() and skipped.
  //
  // Bad beams first: a reading above options.max_reading_m (and a ROBOTLASER1's
  // declared maximum_range is taken as at most that) is NaN in the scan, counted, and
  // the scan's line gets one message in errors(); nothing below uses it.
  //
  // No return and max_range_m: a reading is "no return" by options.no_return_rule, or
  // (ROBOTLASER1 with maximum_range > 0) when it is >= that maximum_range. Every
  // no-return reading is replaced by max_range_m exactly (as a float, and max_range_m is
  // that float widened), and every other reading is < max_range_m, so consumers test
  // `range >= max_range_m`. max_range_m is, in order of preference:
  //   ROBOTLASER1 with maximum_range > 0: max(maximum_range, largest no-return reading);
  //   kAtOrAbove: no_return_at_or_above_m;
  //   kKnownCodes: the largest no-return reading of this scan, else the code seen last in
  //   this log, else the detected code, else kCarmenDefaultMaxRangeM;
  // each rounded to the nearest float, then raised just above the largest other reading
  // if that is not already below it (so the invariant holds for any rule).
  //
  // Stamps: the ipc timestamp is used when it is > 0, below kCarmenMaxStampS, its text
  // resolution is 0.01 s or finer (CarmenStamp), and it is greater than the previous
  // scan's stamp_s by at most options.max_stamp_step_s. Those last tests compare with
  // the previous scan's stamp as emitted (its recorded stamp when that was usable), so
  // emitted stamps strictly increase and a single wild stamp does not shift the time
  // base. Otherwise stamp_s = previous stamp_s + nominal_scan_period_s, or 0 for the
  // first scan, the scan is StampSource::kSynthesised and stamp_issue says why. No rule
  // uses the wall clock: logs are years old and replayed by their recorded stamps.
  //
  // `stop` is checked at every line and within a line at every read chunk, so a
  // shutdown is not held back by a huge line; after a stop, stopped() is true and
  // every later call returns std::nullopt.
  std::optional<CarmenScan> nextScan(std::stop_token stop = {});
  bool stopped() const { return stopped_; }
  // The log's no-return code found at Open (components/CarmenNoReturnSentinel.h).
  std::optional<double> detectedNoReturnCode() const { return detected_code_m_; }

  const CarmenStats& stats() const { return stats_; }
  const std::vector<CarmenLineError>& errors() const { return errors_; }
  // Set when the input could not be read to its end (I/O error, truncated gzip).
  const std::optional<Error>& readError() const { return input_.readError(); }
  const std::string& path() const { return input_.path(); }

 private:
  CarmenLogReader(CarmenReaderOptions options, GzipLineStream input);
  void recordError(Error error);
  void recordNote(Error error);
  CarmenScan makeScan(const std::vector<double>& ranges_m, const BeamGeometry& geometry, const Pose2& T_world_vehicle,
                      const Pose2& T_vehicle_sensor, const CarmenStamp& stamp,
                      std::optional<double> declared_max_range_m, CarmenLaserRecord record);

  CarmenReaderOptions options_;
  GzipLineStream input_;

  double frontlaser_offset_m_ = 0.0;
  float log_no_return_code_m_ = static_cast<float>(kCarmenDefaultMaxRangeM);
  std::optional<double> previous_stamp_s_;
  std::optional<double> detected_code_m_;
  bool stopped_ = false;

  CarmenStats stats_;
  std::vector<CarmenLineError> errors_;
};

}  // namespace tessera
