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
  // civetweb parses the first kParsedHeaderLines header lines and drops any beyond
  // them unseen; with that many, more may have come (a framing header among them),
  // so the framing above cannot be trusted.
  static constexpr int kParsedHeaderLines = 64;
  bool header_lines_cut = false;
};

// The views point into civetweb's request data: valid while the request is handled.
Request ReadRequest(const mg_connection* conn);

}  // namespace tessera::http
