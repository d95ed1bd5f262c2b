#pragma once
// One answer of the gateway's HTTP server, and how it goes out on a civetweb
// connection. Every answer carries "Cache-Control: no-cache" (the map changes under
// every URL); errors carry a short text/plain body.
#include <string>
#include <utility>
#include <vector>

struct mg_connection;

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

// Writes the head (Content-Type and Content-Length unless no_body, Cache-Control,
// then the extra headers, "Connection: close" with close_connection) and, unless
// head_only, the body.
void Send(mg_connection* conn, const Response& r, bool head_only);

}  // namespace tessera::http
