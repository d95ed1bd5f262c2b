#include "gateway/http/Response.h"

#include <CivetServer.h>

namespace tessera::http {

Response TextResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.body += '\n';
  return r;
}

Response InternalError(std::string what) { return TextResponse(500, std::move(what)); }

void Send(mg_connection* conn, const Response& r, bool head_only) {
  std::vector<std::pair<std::string, std::string>> h;
  if (!r.no_body) {
    h.emplace_back("Content-Type", r.content_type);
    h.emplace_back("Content-Length", std::to_string(r.body.size()));
  }
  // The map changes under every URL, so a cached copy may be used only after asking
  // the server (If-None-Match), which answers 304 when it is still right.
  h.emplace_back("Cache-Control", "no-cache");
  h.insert(h.end(), r.headers.begin(), r.headers.end());
  if (!r.close_connection && mg_response_header_start(conn, r.status) >= 0) {
    for (const auto& [k, v] : h) mg_response_header_add(conn, k.c_str(), v.c_str(), -1);
    mg_response_header_send(conn);
  } else {
    // civetweb 1.15 refuses its header API on a connection that asked for a
    // WebSocket upgrade (a refused /ws), and on one whose request it could not
    // parse: the head is written by hand, and the connection closes after it.
    mg_disable_connection_keep_alive(conn);
    std::string head = "HTTP/1.1 " + std::to_string(r.status) + " " + mg_get_response_code_text(conn, r.status) + "\r\n";
    for (const auto& [k, v] : h) head += k + ": " + v + "\r\n";
    head += "Connection: close\r\n\r\n";
    mg_write(conn, head.data(), head.size());
  }
  if (!head_only && !r.no_body && !r.body.empty()) mg_write(conn, r.body.data(), r.body.size());
}

}  // namespace tessera::http
