#pragma once
// What the router needs of a request: civetweb's request_info, read once.
#include <string_view>

struct mg_connection;

namespace tessera::http {

struct Request {
  std::string_view method, path, query;  // path exactly as sent (decode_url=no)
  const char* if_none_match = nullptr;
  const char* authorization = nullptr;
  const char* upgrade = nullptr;
  // Message framing (RFC 9112 section 6): how many Content-Length headers, the first
  // one's value, and whether Transfer-Encoding came.
  int content_length_headers = 0;
  std::string_view content_length;
  bool transfer_encoding = false;
};

// The views point into civetweb's request data: valid while the request is handled.
Request ReadRequest(const mg_connection* conn);

}  // namespace tessera::http
