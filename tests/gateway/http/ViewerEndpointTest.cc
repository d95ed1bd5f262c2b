// / and /index.html: the embedded viewer page (gateway/http/ViewerEndpoint.h).
#include <gtest/gtest.h>


#include "tests/gateway/http/HttpServerFixture.h"

namespace tessera {
namespace {

using namespace http_test;  // the fixture, its source and the raw-socket client

TEST_F(HttpServerTest, ServesViewer) {
  for (const char* path : {"/", "/index.html"}) {
    const Reply r = Get(port, path);
    ASSERT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.header("Content-Type"), "text/html; charset=utf-8");
    EXPECT_NE(r.body.find("/api/status"), std::string::npos);
    // The viewer fetches nothing external (namespace URIs inside scripts are not fetches).
    for (const char* ext : {"src=\"http", "src='http", "url(http", "<link href=\"http", "import \"http"})
      EXPECT_EQ(r.body.find(ext), std::string::npos) << ext;
  }
}

}  // namespace
}  // namespace tessera
