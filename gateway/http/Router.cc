#include "gateway/http/Router.h"

#include <strings.h>

#include <optional>
#include <string>

#include "gateway/TilePath.h"
#include "gateway/http/ViewerEndpoint.h"

namespace tessera::http {

namespace {

constexpr std::string_view kTiles = "/tiles/";

bool IsWebSocketUpgrade(const Request& rq) {
  return rq.upgrade.size() == 9 && strncasecmp(rq.upgrade.data(), "websocket", 9) == 0;
}

bool IsOddPath(std::string_view path) {
  return path.find("..") != std::string_view::npos || path.find('%') != std::string_view::npos ||
         path.find('\\') != std::string_view::npos || path.find("//") != std::string_view::npos;
}

}  // namespace

Router::Router(const HttpServerOptions& options, const MapSource& source, TileCache& cache, MapSync& sync,
               RequestCounters& counters, const WebSocketFeed& feed, const FoxgloveFeed& foxglove,
               std::chrono::steady_clock::time_point started)
    : options_(options),
      counters_(counters),
      feed_(feed),
      foxglove_(foxglove),
      auth_(options.bearer_token),
      tiles_(options, source, cache, sync, counters),
      exports_(options, source, counters),
      status_(options, source, cache, sync, counters, feed, started),
      metrics_(source, cache, counters, feed, foxglove) {}

Response Router::handle(const Request& rq, Upgrade* upgrade) {
  ++counters_.requests;
  // First of all: a head of more header lines than the server takes is refused
  // whole, and the connection closed (what follows it is not read as a request).
  if (rq.header_lines >= Request::kMaxHeaderLines) {
    Response r = TextResponse(431, "request header fields too large: at most " +
                                       std::to_string(Request::kMaxHeaderLines - 1) + " header lines");
    r.close_connection = true;
    return r;
  }
  if (IsOddPath(rq.path)) ++counters_.odd_paths;  // still routed: none matches a route, so 400 or 404
  if (!auth_.authorized(rq)) return BearerAuth::Unauthorized();
  if (rq.method != "GET" && rq.method != "HEAD") {
    Response r = TextResponse(405, "method not allowed: only GET and HEAD");
    r.headers.emplace_back("Allow", "GET, HEAD");
    return r;
  }
  // GET and HEAD carry no body here. One that says it has one, or two lengths (the
  // request-smuggling pair a proxy in front may read differently), is refused
  // rather than answered: what follows on the connection would be ambiguous.
  // The body is not read, so the connection closes after the answer.
  if (rq.content_length_headers > 1 || (rq.content_length_headers == 1 && rq.transfer_encoding)) {
    Response r = TextResponse(400, "bad request: conflicting Content-Length / Transfer-Encoding headers");
    r.close_connection = true;
    return r;
  }
  if (rq.transfer_encoding || (rq.content_length_headers == 1 && rq.content_length != "0")) {
    Response r = TextResponse(400, "bad request: GET and HEAD take no body");
    r.close_connection = true;
    return r;
  }
  return route(rq, upgrade);
}

// The routes, exact paths except the tile prefix.
Response Router::route(const Request& rq, Upgrade* upgrade) {
  const std::string_view path = rq.path;
  if (path.substr(0, kTiles.size()) == kTiles || path == "/tiles") {
    const std::optional<TileAddress> t = path == "/tiles" ? std::nullopt : ParseTilePath(path.substr(kTiles.size()));
    if (!t) return TextResponse(400, "bad tile path: expected /tiles/{z}/{x}/{y}.png with decimal z, x, y");
    const std::optional<BlockReduction> reduction = ReduceParam(rq.query);
    if (!reduction) return TextResponse(400, "bad reduce: expected ?reduce=max (walls first, the default) or ?reduce=mean");
    return tiles_.get(t->z, t->x, t->y, *reduction, rq.if_none_match);
  }
  if (ExportEndpoint::Serves(path)) return exports_.get(path, rq.query);
  if (path == "/ws") return webSocket(rq, upgrade);
  if (path == "/foxglove") return foxgloveSocket(rq, upgrade);
  if (path == "/api/status") return status_.get(rq.query);
  if (path == "/metrics") return metrics_.get();
  if (ViewerEndpoint::Serves(path)) return ViewerEndpoint::Get();
  return TextResponse(404, "not found");
}

// A plain GET is a 400; beyond max_websocket_clients a 503; else the upgrade goes
// on (WebSocketFeed::admit decides for good).
Response Router::webSocket(const Request& rq, Upgrade* upgrade) const {
  if (!IsWebSocketUpgrade(rq)) return TextResponse(400, "/ws is a WebSocket: send Upgrade: websocket");
  if (feed_.full()) {
    return TextResponse(503, "too many WebSocket clients (" + std::to_string(options_.max_websocket_clients) + ")");
  }
  *upgrade = Upgrade::kChangeFeed;
  return {};
}

// As /ws, and the client must offer the one subprotocol spoken here: a WebSocket
// client that did not ask for it would not understand a word.
Response Router::foxgloveSocket(const Request& rq, Upgrade* upgrade) const {
  const std::string proto(foxglove::kSubprotocol);
  if (!IsWebSocketUpgrade(rq)) {
    return TextResponse(400, "/foxglove is a WebSocket (Foxglove protocol): send Upgrade: websocket and "
                             "Sec-WebSocket-Protocol: " + proto);
  }
  if (!foxglove::OffersSubprotocol(rq.websocket_protocol)) {
    return TextResponse(400, "/foxglove speaks only the WebSocket subprotocol " + proto +
                             ": send Sec-WebSocket-Protocol: " + proto);
  }
  if (foxglove_.full()) {
    return TextResponse(503, "too many Foxglove clients (" + std::to_string(options_.max_foxglove_clients) + ")");
  }
  *upgrade = Upgrade::kFoxglove;
  return {};
}

}  // namespace tessera::http
