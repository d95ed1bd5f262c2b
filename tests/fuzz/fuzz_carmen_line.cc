// libFuzzer target for the pure CARMEN line parser (components/CarmenLogReader.h).
// The input is one line as the reader would pass it. Beyond "no crash, no sanitizer
// report", it checks the parser's promises: errors name the line, and accepted laser
// records hold exactly the declared beams, all finite and non-negative.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <variant>

#include "components/CarmenLogReader.h"

namespace {

constexpr int64_t kLine = 42;

void Require(bool condition) {
  if (!condition) std::abort();
}

void CheckRanges(const std::vector<double>& ranges) {
  for (double r : ranges) Require(std::isfinite(r) && r >= 0.0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const tessera::Expected<tessera::CarmenLine> parsed =
      tessera::ParseCarmenLine(line, tessera::CarmenParseContext{kLine});
  if (!parsed.ok()) {
    Require(parsed.error().message.rfind("line 42: ", 0) == 0);
    return 0;
  }
  if (const auto* f = std::get_if<tessera::CarmenFlaser>(&*parsed)) {
    Require(f->ranges_m.size() >= 2 && static_cast<int64_t>(f->ranges_m.size()) <= tessera::kCarmenMaxBeamCount);
    CheckRanges(f->ranges_m);
    Require(f->robot_pose.isFinite() && f->odom_pose.isFinite() && std::isfinite(f->ipc_stamp.value_s));
  } else if (const auto* r = std::get_if<tessera::CarmenRobotLaser>(&*parsed)) {
    Require(static_cast<int>(r->ranges_m.size()) == r->geometry.beam_count);
    Require(r->geometry.validate().ok());
    CheckRanges(r->ranges_m);
    for (double v : r->remissions) Require(std::isfinite(v));
    Require(r->laser_pose.isFinite() && r->robot_pose.isFinite());
  } else if (const auto* o = std::get_if<tessera::CarmenOdom>(&*parsed)) {
    Require(o->pose.isFinite());
  } else if (const auto* n = std::get_if<tessera::CarmenNeff>(&*parsed)) {
    Require(std::isfinite(n->value));
  }
  return 0;
}
