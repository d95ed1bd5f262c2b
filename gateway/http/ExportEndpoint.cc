#include "gateway/http/ExportEndpoint.h"

#include <charconv>
#include <chrono>
#include <string>

#include "gateway/MapExport.h"
#include "gateway/TarArchive.h"
#include "gateway/http/BearerAuth.h"

namespace tessera::http {

std::optional<int> LevelParam(std::string_view query) {
  if (!HasQueryParameter(query, "level")) return std::nullopt;
  std::string value;
  if (!QueryValue(query, "level", &value) || value.empty() || value.size() > 2) return -1;
  for (char c : value)
    if (c < '0' || c > '9') return -1;
  int v = -1;
  std::from_chars(value.data(), value.data() + value.size(), v);
  return v <= 40 ? v : -1;
}

std::optional<BlockReduction> ReduceParam(std::string_view query) {
  if (!HasQueryParameter(query, "reduce")) return BlockReduction::kMax;
  std::string value;
  if (!QueryValue(query, "reduce", &value)) return std::nullopt;
  if (value == "max") return BlockReduction::kMax;
  if (value == "mean") return BlockReduction::kMean;
  return std::nullopt;
}

Response ExportEndpoint::get(std::string_view path, std::string_view query) {
  const std::optional<int> level = LevelParam(query);
  if (level && *level < 0) return TextResponse(400, "bad level: expected ?level=K with K a decimal in [0, 40]");
  const std::optional<BlockReduction> reduction = ReduceParam(query);
  if (!reduction) return TextResponse(400, "bad reduce: expected ?reduce=max (walls first, the default) or ?reduce=mean");
  MapExportOptions eo;
  eo.level = level.value_or(0);
  eo.reduction = *reduction;
  eo.max_cells = options_.max_export_cells;
  std::lock_guard lock(mu_);
  auto plan = PlanMapExport(source_, eo);
  if (!plan) {
    if (plan.error().kind == ErrorKind::kOutOfRange) return TextResponse(413, plan.error().message);
    return TextResponse(400, plan.error().message);
  }
  Response r;
  r.headers.emplace_back("X-Map-Version", std::to_string(plan->version));
  if (path == "/map.yaml") {
    r.content_type = "application/yaml";
    r.body = MapYaml(*plan, "map.pgm");
  } else if (path == "/map.pgm") {
    auto pgm = MapPgm(source_, *plan);
    if (!pgm) return InternalError(pgm.error().ToString());
    r.content_type = "image/x-portable-graymap";
    r.body = std::move(*pgm);
  } else if (path == "/map.tar") {
    // map.yaml and map.pgm of one plan (one version): the pair map_server loads, as
    // one download that cannot mix two versions of a live map.
    auto pgm = MapPgm(source_, *plan);
    if (!pgm) return InternalError(pgm.error().ToString());
    const int64_t now_s = std::chrono::duration_cast<std::chrono::seconds>(
                              std::chrono::system_clock::now().time_since_epoch()).count();
    TarArchive tar;
    if (auto s = tar.add("map.yaml", MapYaml(*plan, "map.pgm"), now_s); !s) return InternalError(s.error().ToString());
    if (auto s = tar.add("map.pgm", *pgm, now_s); !s) return InternalError(s.error().ToString());
    r.content_type = "application/x-tar";
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"map.tar\"");
    r.body = tar.finish();
  } else {
    auto png = MapPng(source_, *plan, options_.tiles);
    if (!png) return InternalError(png.error().ToString());
    r.content_type = "image/png";
    r.body.assign(png->begin(), png->end());
  }
  ++counters_.exports;
  return r;
}

}  // namespace tessera::http
