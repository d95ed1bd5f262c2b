#include "gateway/http/TileEndpoint.h"

#include <exception>
#include <string>
#include <vector>

#include "gateway/TileRenderer.h"

namespace tessera::http {

namespace {

uint64_t Fnv1a64(const std::vector<uint8_t>& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) {
    h ^= b;
    h *= 1099511628211ull;
  }
  return h;
}

std::string Hex64(uint64_t v) {
  char buf[17];
  for (int i = 15; i >= 0; --i, v >>= 4) buf[i] = "0123456789abcdef"[v & 15];
  buf[16] = '\0';
  return buf;
}

}  // namespace

bool EtagMatches(std::string_view header, std::string_view etag) {
  size_t i = 0;
  while (i < header.size()) {
    while (i < header.size() && (header[i] == ' ' || header[i] == '\t' || header[i] == ',')) ++i;
    if (i >= header.size()) break;
    if (header[i] == '*') return true;
    if (header.substr(i, 2) == "W/") i += 2;
    if (i >= header.size() || header[i] != '"') return false;  // malformed: no match
    const size_t end = header.find('"', i + 1);
    if (end == std::string_view::npos) return false;
    if (header.substr(i, end + 1 - i) == etag) return true;
    i = end + 1;
  }
  return false;
}

Response TileEndpoint::get(int z, int x, int y, BlockReduction reduction, std::string_view if_none_match) {
  const TilePyramid p = sync_.sync();
  const uint64_t version = sync_.version();  // read before the render: see TileCache.h
  if (auto cells = p.tileCells(z, x, y); !cells) {
    return TextResponse(404, "tile not in the pyramid: " + cells.error().message);
  }
  const TileKey key{p.maxZoom(), p.originX(), p.originTop(), z, x, y, reduction};
  std::shared_ptr<const CachedTile> t = cache_.find(key);
  if (!t) {
    RenderResult rendered = renderOnce(key, p, version);
    if (!rendered.tile) return *rendered.failure;
    t = rendered.tile;
  }
  Response r;
  r.headers.emplace_back("ETag", t->etag);
  if (!if_none_match.empty() && EtagMatches(if_none_match, t->etag)) {
    r.status = 304;
    r.no_body = true;
    return r;
  }
  ++counters_.tiles_served;
  r.content_type = "image/png";
  r.body = t->png;
  return r;
}

TileEndpoint::RenderResult TileEndpoint::renderOnce(const TileKey& key, const TilePyramid& p, uint64_t version) {
  std::shared_ptr<Flight> f;
  bool leader = false;
  {
    std::lock_guard lock(flights_mu_);
    auto& slot = flights_[key];
    if (!slot) {
      slot = std::make_shared<Flight>();
      slot->version = version;
      leader = true;
    } else if (slot->version < version) {
      // That render started before a change this request has seen: not joined.
      return render(key, p, version);
    }
    f = slot;
  }
  if (!leader) {
    std::unique_lock lock(f->mu);
    f->cv.wait(lock, [&] { return f->done; });
    if (f->tile) return {f->tile, std::nullopt};
    return {nullptr, f->error};
  }
  RenderResult out = render(key, p, version);
  {
    std::lock_guard lock(flights_mu_);
    flights_.erase(key);
  }
  {
    std::lock_guard lock(f->mu);
    f->tile = out.tile;
    f->error = out.failure;
    f->done = true;
  }
  f->cv.notify_all();
  return out;
}

TileEndpoint::RenderResult TileEndpoint::render(const TileKey& key, const TilePyramid& p, uint64_t version) {
  try {
    auto indices = RenderTileIndices(source_, p, key.z, key.x, key.y, key.reduction);
    if (!indices) {
      if (indices.error().kind == ErrorKind::kOutOfRange) {
        return {nullptr, TextResponse(404, "tile not in the pyramid: " + indices.error().message)};
      }
      return {nullptr, InternalError(indices.error().ToString())};
    }
    auto png = EncodeTilePng(*indices, options_.tiles);
    if (!png) return {nullptr, InternalError(png.error().ToString())};
    auto fresh = std::make_shared<CachedTile>();
    // A hash of the bytes: equal tiles keep their tag across re-renders, evictions
    // and restarts, so a revalidation costs a 304 wherever nothing changed.
    fresh->etag = "\"" + Hex64(Fnv1a64(*png)) + "\"";
    fresh->png.assign(png->begin(), png->end());
    cache_.insert(key, fresh, version);
    return {fresh, std::nullopt};
  } catch (const std::exception& e) {
    return {nullptr, InternalError(std::string("internal error: ") + e.what())};
  }
}

}  // namespace tessera::http
