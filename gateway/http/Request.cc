#include "gateway/http/Request.h"

#include <CivetServer.h>
#include <strings.h>

namespace tessera::http {

static_assert(Request::kParsedHeaderLines == MG_MAX_HEADERS, "civetweb's header array changed size");

Request ReadRequest(const mg_connection* conn) {
  const mg_request_info* ri = mg_get_request_info(conn);
  Request rq;
  rq.method = ri->request_method;
  // decode_url=no: this is the path exactly as sent.
  const char* raw = ri->local_uri_raw != nullptr ? ri->local_uri_raw : ri->local_uri;
  rq.path = raw != nullptr ? raw : "";
  rq.query = ri->query_string != nullptr ? ri->query_string : "";
  rq.if_none_match = mg_get_header(conn, "If-None-Match");
  rq.authorization = mg_get_header(conn, "Authorization");
  rq.upgrade = mg_get_header(conn, "Upgrade");
  rq.header_lines_cut = ri->num_headers >= Request::kParsedHeaderLines;
  for (int i = 0; i < ri->num_headers; ++i) {
    const mg_header& h = ri->http_headers[i];
    if (strcasecmp(h.name, "Content-Length") == 0) {
      if (rq.content_length_headers++ == 0) rq.content_length = h.value;
    } else if (strcasecmp(h.name, "Transfer-Encoding") == 0) {
      rq.transfer_encoding = true;
    }
  }
  return rq;
}

}  // namespace tessera::http
