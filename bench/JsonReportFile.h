#pragma once
// Writes a benchmark's JSON report: pretty-printed (two spaces), one trailing newline.
#include <nlohmann/json.hpp>
#include <string>

#include "core/Expected.h"

namespace tessera {

Status WriteJsonReport(const std::string& path, const nlohmann::json& report);
Status WriteJsonReport(const std::string& path, const nlohmann::ordered_json& report);

}  // namespace tessera
