// What is refused before routing (gateway/http/EarlyRefusal.h): the methods the
// router takes, and how request targets are split or refused.
#include "gateway/http/EarlyRefusal.h"

#include <gtest/gtest.h>

namespace tessera::http {
namespace {

TEST(EarlyRefusal, RoutedMethods) {
  for (const char* m : {"GET", "HEAD", "POST", "PUT", "DELETE", "OPTIONS", "PATCH"}) EXPECT_TRUE(IsRoutedMethod(m)) << m;
  for (const char* m : {"TRACE", "CONNECT", "BREW", "get", "PROPFIND", ""}) EXPECT_FALSE(IsRoutedMethod(m)) << m;
  EXPECT_TRUE(IsMethodToken("BREW"));
  EXPECT_FALSE(IsMethodToken("GE T"));
  EXPECT_FALSE(IsMethodToken(std::string(33, 'A')));
}

TEST(EarlyRefusal, OriginFormIsSplitAsSent) {
  const auto t = SplitTarget("/tiles/0/0/0.png?token=a%2Bb&x", "127.0.0.1", 8080);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->path, "/tiles/0/0/0.png");
  EXPECT_EQ(t->query, "token=a%2Bb&x");
  EXPECT_FALSE(t->absolute);
  const auto dots = SplitTarget("/%2e%2e/x", "127.0.0.1", 8080);  // not decoded
  ASSERT_TRUE(dots);
  EXPECT_EQ(dots->path, "/%2e%2e/x");
}

TEST(EarlyRefusal, AbsoluteUrisForThisServerOnly) {
  for (const char* uri : {"http://127.0.0.1:8080/api/status", "HTTP://localhost:8080/api/status",
                          "http://127.9.9.9:8080/api/status", "http://[::1]:8080/api/status"}) {
    const auto t = SplitTarget(uri, "127.0.0.1", 8080);
    ASSERT_TRUE(t) << uri;
    EXPECT_EQ(t->path, "/api/status") << uri;
    EXPECT_TRUE(t->absolute) << uri;
  }
  const auto bound = SplitTarget("http://10.1.2.3:80", "10.1.2.3", 80);
  ASSERT_TRUE(bound);
  EXPECT_EQ(bound->path, "/");
  for (const char* uri : {"http://elsewhere.example/", "http://127.0.0.1:8081/", "http://127.0.0.1/",
                          "http://127.0.0.1:80x/", "http://[::1/", "https://127.0.0.1:8080/", "*", "", "api/status",
                          "127.0.0.1:8080"})
    EXPECT_FALSE(SplitTarget(uri, "127.0.0.1", 8080)) << uri;
}

TEST(EarlyRefusal, AnswersClose) {
  const Response r = MethodNotRouted();
  EXPECT_EQ(r.status, 405);
  EXPECT_TRUE(r.close_connection);
  EXPECT_EQ(UnroutedTarget("GET").status, 400);
  EXPECT_EQ(UnroutedTarget("OPTIONS").status, 405);
  EXPECT_TRUE(UnroutedTarget("GET").close_connection);
  EXPECT_TRUE(RefusedBeforeRouting(431, "too large").close_connection);
}

}  // namespace
}  // namespace tessera::http
