#include "bench/JsonReportFile.h"

#include <fstream>

namespace tessera {

namespace {

template <class Json>
Status Write(const std::string& path, const Json& report) {
  std::ofstream out(path);
  out << report.dump(2) << "\n";
  out.close();
  if (!out) return MakeError(ErrorKind::kIo, "cannot write " + path);
  return OkStatus();
}

}  // namespace

Status WriteJsonReport(const std::string& path, const nlohmann::json& report) { return Write(path, report); }
Status WriteJsonReport(const std::string& path, const nlohmann::ordered_json& report) { return Write(path, report); }

}  // namespace tessera
