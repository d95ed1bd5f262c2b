#pragma once
// What the router needs of a request, read once from the parsed head by the
// connection that received it (gateway/http/HttpSession.cc). No HTTP library here:
// the router and the endpoints see only this.
#include <string_view>

namespace tessera::http {

struct Request {
  std::string_view method, path, query;  // path exactly as sent: no %-decoding
  // Empty when the header is absent.
  std::string_view if_none_match, authorization, upgrade;
  // Sec-WebSocket-Protocol, several headers joined with ", " (empty when absent).
  std::string_view websocket_protocol;
  // Message framing (RFC 9112 section 6): how many Content-Length headers, the first
  // one's value, and whether Transfer-Encoding came.
  int content_length_headers = 0;
  std::string_view content_length;
  bool transfer_encoding = false;
  // Header lines in the head. The server refuses heads of kMaxHeaderLines or more
  // (431): beside max_request_bytes, a bound on the fields one request makes the
  // server index and compare.
  static constexpr int kMaxHeaderLines = 64;
  int header_lines = 0;
};

}  // namespace tessera::http
