#pragma once
// Detection of a CARMEN log's own no-return code: the value a sensor writes for "no
// return" when it is none of the codes the reader knows (CarmenLogReader.h), for
// example a saturated millimetre counter (32.767 m, 65.535 m). Read as a range, such
// a code becomes an obstacle at the end of a long false free ray.
//
// The rule, over a window of scans (CarmenLogReader: the log's first
// CarmenReaderOptions::no_return_detect_scans scans, readings above max_reading_m
// left out as bad beams). Let c be the largest reading of the window. c is the log's
// no-return code (a sentinel, not a wall) when all of these hold:
//   1. it recurs exactly, in many scans: the number of scans holding a reading equal
//      to c (the text's double, compared exactly) is at least
//      max(kCarmenSentinelMinScans, ceil(kCarmenSentinelMinScanFraction * scans));
//   2. it is above every other reading, apart: the window has other readings, and
//      each is at most c - kCarmenSentinelMinGapM. A measured surface is seen with
//      the sensor's noise (the same wall at 7.98, 7.99, 8.00); a code is written
//      exactly, and nothing is measured just below it;
//   3. c > 0 and it is not already a known code (the reader's rule covers those).
// Otherwise there is no detected code. The rule depends on the window's readings
// only (not their order), so it is deterministic. The reader then treats readings
// equal to c, and only those, as no return: a wall taken for a code by mistake costs
// the readings at exactly its distance, never the farther ones. What the rule cannot
// know (a sensor whose real readings reach its code, a code rarer than rule 1) is
// for NoReturnRule::kAtOrAbove (`tessera laser --no-return-at-or-above-m`).
#include <cstdint>
#include <optional>
#include <vector>

namespace tessera {

inline constexpr int64_t kCarmenSentinelMinScans = 5;
inline constexpr double kCarmenSentinelMinScanFraction = 0.02;
inline constexpr double kCarmenSentinelMinGapM = 0.10;

class CarmenNoReturnSentinel {
 public:
  // One scan's readings, those above the sensor's ceiling already left out.
  void addScan(const std::vector<double>& ranges_m);
  int64_t scans() const { return scans_; }
  // The detected code by the rule above; `is_known_code` says which values the
  // reader's own rule already treats as no return (rule 3).
  std::optional<double> decide(bool (*is_known_code)(double)) const;

 private:
  int64_t scans_ = 0;
  std::optional<double> largest_;         // c
  int64_t scans_with_largest_ = 0;
  std::optional<double> below_largest_;  // the largest reading < c
};

}  // namespace tessera
