#pragma once
// What the HTTP server's tests share (tests/gateway/HttpServerTest.cc and
// tests/gateway/http/*Test.cc): a source, a server on a free port, and the
// HttpServerTest fixture. Outside an anonymous namespace, so that every file's
// TEST_F(HttpServerTest, ...) names the same fixture type.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "gateway/HttpServer.h"
#include "gateway/WorldGridMapSource.h"
#include "tests/gateway/HttpTestClient.h"

namespace tessera::http_test {

// The server's source in these tests: a WorldGrid behind the MapSource interface,
// with status fields that overlap the server's own.
class FakeSource : public WorldGridMapSource {
 public:
  FakeSource() : WorldGridMapSource(0.05) {
    add(1, 2, -3.0f, 10.0f);
    add(3, 4, 3.0f, 10.0f);  // bounds [1, 4) x [2, 5): Z = 0, origin (1, 5)
    setStatus({{"sensors", {{"seen", 2}}}, {"map", {{"samples_fused", 5}, {"version", 999}}}});
  }
};

inline std::unique_ptr<HttpServer> StartOrDie(const MapSource& source, HttpServerOptions o = {}) {
  o.port = 0;
  auto s = HttpServer::Start(o, source);
  if (!s.ok()) {
    ADD_FAILURE() << s.error().ToString();
    return nullptr;
  }
  return std::move(*s);
}

class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server = StartOrDie(source);
    ASSERT_NE(server, nullptr);
    port = server->port();
    ASSERT_GT(port, 0);
  }
  FakeSource source;
  std::unique_ptr<HttpServer> server;
  int port = 0;
};

inline Reply GetWith(int port, const std::string& path, const std::string& headers) {
  return Exchange(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + headers + "\r\n");
}

inline constexpr const char* kToken = "s3cret-token-0123456789";

}  // namespace tessera::http_test
