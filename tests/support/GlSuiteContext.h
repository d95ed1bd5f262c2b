#pragma once
// One headless GL context for a whole test suite (creating one is slow on llvmpipe,
// and its display is initialised once for the suite).
// A machine without any EGL device skips every test of the suite with the reason, or
// fails it where GL is required (support/GlRequired.h, CI=true); it never passes silently.
//
//   class MyGlTest : public GlSuiteContext {};  // context() in the tests
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "fusion/EglContext.h"
#include "support/GlRequired.h"

namespace tessera::testing_gl {

class GlSuiteContext : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto ctx = EglContext::Create({});
    if (ctx) {
      Context() = std::move(*ctx);
    } else {
      SkipReason() = ctx.error().ToString();
    }
  }
  static void TearDownTestSuite() {
    Context().reset();
    SkipReason().clear();
  }
  void SetUp() override {
    if (!Context()) TESSERA_GL_UNAVAILABLE("no EGL device for a headless GL context: " << SkipReason());
  }
  static EglContext& context() { return *Context(); }

 private:
  static std::unique_ptr<EglContext>& Context() {
    static std::unique_ptr<EglContext> c;
    return c;
  }
  static std::string& SkipReason() {
    static std::string s;
    return s;
  }
};

}  // namespace tessera::testing_gl
