#include <gtest/gtest.h>

#include "app/ChildProcess.h"

namespace tessera {
namespace {

TEST(ChildEnvironment, AddsTheHugePageTunable) {
  const char* env[] = {"PATH=/usr/bin", "HOME=/root", nullptr};
  EXPECT_EQ(ChildEnvironment(env),
            (std::vector<std::string>{"PATH=/usr/bin", "HOME=/root", "GLIBC_TUNABLES=glibc.malloc.hugetlb=1"}));
}

TEST(ChildEnvironment, AppendsToOtherTunablesAndKeepsAnExplicitSetting) {
  const char* other[] = {"GLIBC_TUNABLES=glibc.malloc.arena_max=2", nullptr};
  EXPECT_EQ(ChildEnvironment(other),
            (std::vector<std::string>{"GLIBC_TUNABLES=glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1"}));
  const char* empty[] = {"GLIBC_TUNABLES=", nullptr};
  EXPECT_EQ(ChildEnvironment(empty), (std::vector<std::string>{"GLIBC_TUNABLES=glibc.malloc.hugetlb=1"}));
  const char* explicit_off[] = {"GLIBC_TUNABLES=glibc.malloc.hugetlb=0", nullptr};
  EXPECT_EQ(ChildEnvironment(explicit_off), (std::vector<std::string>{"GLIBC_TUNABLES=glibc.malloc.hugetlb=0"}));
}

TEST(ChildEnvironment, TesseraHugePagesZeroOptsOut) {
  const char* env[] = {"TESSERA_HUGE_PAGES=0", "GLIBC_TUNABLES=glibc.malloc.arena_max=2", nullptr};
  EXPECT_EQ(ChildEnvironment(env),
            (std::vector<std::string>{"TESSERA_HUGE_PAGES=0", "GLIBC_TUNABLES=glibc.malloc.arena_max=2"}));
  const char* none[] = {"TESSERA_HUGE_PAGES=0", nullptr};
  EXPECT_EQ(ChildEnvironment(none), (std::vector<std::string>{"TESSERA_HUGE_PAGES=0"}));
}

}  // namespace
}  // namespace tessera
