#include "app/OptionChecks.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/LogEscape.h"
#include "core/Utf8.h"
#include "core/VehicleName.h"

namespace tessera {

namespace {

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string IntervalText(double min, double max, IntervalEnds ends) {
  const bool open_low = ends == IntervalEnds::kOpenLow || ends == IntervalEnds::kOpen;
  const bool open_high = ends == IntervalEnds::kOpenHigh || ends == IntervalEnds::kOpen;
  return std::string(open_low ? "]" : "[") + Number(min) + ", " + Number(max) + (open_high ? "[" : "]");
}

std::string FiniteInError(const std::string& text, double min, double max, IntervalEnds ends) {
  // As CLI11 reads a floating option (strtold over the whole string), then as the
  // double the option holds: "1e400" is a long double but an infinite double.
  char* end = nullptr;
  errno = 0;
  const long double wide = std::strtold(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) return "'" + text + "' is not a number";
  const double v = static_cast<double>(wide);
  const std::string want = "a finite number in " + IntervalText(min, max, ends);
  if (!std::isfinite(v)) return "must be " + want + ", not " + text;
  const bool open_low = ends == IntervalEnds::kOpenLow || ends == IntervalEnds::kOpen;
  const bool open_high = ends == IntervalEnds::kOpenHigh || ends == IntervalEnds::kOpen;
  const bool low_ok = open_low ? v > min : v >= min;
  const bool high_ok = open_high ? v < max : v <= max;
  if (!low_ok || !high_ok) return "must be " + want + ", not " + text;
  return "";
}

}  // namespace

std::string SensorIdError(const std::string& id) {
  if (id.empty() || id.size() > 64) return "--sensor-id must have 1..64 characters";
  for (const char c : id)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return "--sensor-id must not contain control characters (it is written into log lines)";
  if (!IsUtf8(id)) return "--sensor-id must be UTF-8 text (fusion refuses other ids)";
  return "";
}

CLI::Validator VehicleNameCheck() {
  return CLI::Validator(
      [](std::string& name) {
        const std::string e = VehicleNameError(name);
        return e.empty() ? e : "'" + EscapeForLog(name) + "' " + e;
      },
      "ROS 2 name token");
}

CLI::Validator FiniteIn(double min, double max, IntervalEnds ends) {
  return CLI::Validator([=](std::string& text) { return FiniteInError(text, min, max, ends); },
                        "in " + IntervalText(min, max, ends));
}

}  // namespace tessera
