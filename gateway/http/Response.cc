#include "gateway/http/Response.h"

#include <boost/beast/http/status.hpp>
#include <ostream>

namespace tessera::http {

Response TextResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.body += '\n';
  return r;
}

Response InternalError(std::string what) { return TextResponse(500, std::move(what)); }

std::string SerializeHead(const Response& r) {
  namespace bh = boost::beast::http;
  std::string h = "HTTP/1.1 " + std::to_string(r.status) + " ";
  const auto reason = bh::obsolete_reason(bh::int_to_status(static_cast<unsigned>(r.status)));
  h.append(reason.data(), reason.size());
  h += "\r\n";
  if (!r.no_body) {
    h += "Content-Type: " + r.content_type + "\r\n";
    h += "Content-Length: " + std::to_string(r.body.size()) + "\r\n";
  }
  // The map changes under every URL, so a cached copy may be used only after asking
  // the server (If-None-Match), which answers 304 when it is still right.
  h += "Cache-Control: no-cache\r\n";
  for (const auto& [k, v] : r.headers) h += k + ": " + v + "\r\n";
  if (r.close_connection) h += "Connection: close\r\n";
  h += "\r\n";
  return h;
}

}  // namespace tessera::http
