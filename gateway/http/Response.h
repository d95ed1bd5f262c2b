#pragma once
// One answer of the gateway's HTTP server, and its bytes on the wire. Every answer
// carries "Cache-Control: no-cache" (the map changes under every URL); errors carry
// a short text/plain body.
#include <string>
#include <utility>
#include <vector>

namespace tessera::http {

struct Response {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  bool no_body = false;  // 304: headers only, no Content-Length
  // Close the connection after this answer ("Connection: close"): what follows on
  // it cannot be framed (or the request was not understood).
  bool close_connection = false;
};

// A text/plain answer: `body` and a newline.
Response TextResponse(int status, std::string body);
// 500 with `what` as the body.
Response InternalError(std::string what);

// The status line and headers of `r` as HTTP/1.1: Content-Type and Content-Length
// unless no_body, Cache-Control, the extra headers, "Connection: close" with
// close_connection, and the blank line. The body goes after it unless the request
// was a HEAD (whose Content-Length still names the body a GET would get).
std::string SerializeHead(const Response& r);

}  // namespace tessera::http
