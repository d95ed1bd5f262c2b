#pragma once
// What a GL test does when it cannot get a headless GL context: skip, naming why, or,
// where GL coverage is required, fail. Required: CI=true (CI and
// ../shared/tools/fresh-machine.sh set it) or TESSERA_REQUIRE_GL=1; TESSERA_REQUIRE_GL=0
// overrides CI for a CI-like run on a machine known to lack EGL. Without the rule a
// missing EGL device (a package left out, a broken driver) would leave CI green with
// no GL test run at all.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string_view>

namespace tessera::testing_gl {

inline bool GlRequired() {
  if (const char* r = std::getenv("TESSERA_REQUIRE_GL")) return std::string_view(r) != "0";
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string_view(ci) == "true";
}

}  // namespace tessera::testing_gl

// In a test body or SetUp: returns from it, skipped or failed as above.
#define TESSERA_GL_UNAVAILABLE(why)                                                                      \
  do {                                                                                                   \
    if (::tessera::testing_gl::GlRequired())                                                             \
      GTEST_FAIL() << "GL is required here (CI=true or TESSERA_REQUIRE_GL=1) but unavailable: " << why;  \
    else                                                                                                 \
      GTEST_SKIP() << why;                                                                               \
  } while (0)
