#include "gateway/http/ViewerEndpoint.h"

#include <cstddef>

namespace tessera {
namespace detail {
// gateway/web/index.html, generated into the build tree (gateway/web/EmbedViewer.cmake).
extern const unsigned char kViewerHtml[];
extern const std::size_t kViewerHtmlSize;
}  // namespace detail

namespace http {

Response ViewerEndpoint::Get() {
  Response r;
  r.content_type = "text/html; charset=utf-8";
  r.body.assign(reinterpret_cast<const char*>(detail::kViewerHtml), detail::kViewerHtmlSize);
  return r;
}

}  // namespace http
}  // namespace tessera
