#pragma once
// The check every numeric option of `tessera` takes: a finite number within its
// range. CLI::Range alone lets NaN through (every comparison with NaN is false), and a
// value too large for the option's type parses as an infinity; both would reach an
// options struct's TESSERA_CHECK, or turn a limit off. tests/app/OptionRefusalTest.cc
// sweeps every numeric option with NaN, the infinities and far out-of-range values.
#include <CLI/CLI.hpp>

namespace tessera {

// Which ends of an interval belong to it.
enum class IntervalEnds { kClosed, kOpenLow, kOpenHigh, kOpen };

// A finite number in [min, max] (ends as `ends` says). The refusal names the
// value and the interval; CLI11 prefixes it with the option's name.
CLI::Validator FiniteIn(double min, double max, IntervalEnds ends = IntervalEnds::kClosed);

// A sensor id as `tessera laser` and `tessera depth` take it: 1..64 bytes, no control
// character (the id is written into every log line about the sensor, on every host).
// The refusal names --sensor-id.
std::string SensorIdError(const std::string& id);

// A vehicle name as `--vehicle` takes it (core/VehicleName.h): a ROS 2 name token,
// since fusion publishes the vehicle's map under it. CLI11 prefixes the refusal
// with the option's name.
CLI::Validator VehicleNameCheck();

}  // namespace tessera
