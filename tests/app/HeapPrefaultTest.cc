#include "app/HeapPrefault.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdlib>
#include <cstring>
#include <vector>

// The sanitizers bring allocators of their own (gcc defines __SANITIZE_*, clang has
// __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TESSERA_SANITIZED_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define TESSERA_SANITIZED_MALLOC 1
#endif
#endif

namespace tessera {
namespace {

// Faults taken to allocate 32 MB in 2 MB blocks (a decoded SICK model is 2.4 MB),
// write every byte and free them again.
long FaultsOfA32MbWorkingSet() {
  const long f0 = ProcessMinorFaults();
  std::vector<char*> blocks;
  for (int i = 0; i < 16; ++i) {
    auto* b = static_cast<char*>(std::malloc(size_t{2} << 20));
    std::memset(b, 1, size_t{2} << 20);
    blocks.push_back(b);
  }
  for (char* b : blocks) std::free(b);
  return ProcessMinorFaults() - f0;
}

// One test, in this order, in its own process (mallopt settings are global): the
// working set first on a heap as glibc sets it (fresh memory: a fault per page),
// then the prefault, then the same working set again (the prefaulted heap: next to
// no faults). A prefault that did nothing would leave the second count near the
// first.
TEST(HeapPrefault, AWorkingSetWithinThePrefaultedHeapTakesNextToNoPageFaults) {
#ifdef TESSERA_SANITIZED_MALLOC
  GTEST_SKIP() << "a sanitizer's allocator, not glibc's: mallopt does not apply";
#endif
  const long before = FaultsOfA32MbWorkingSet();
  // 32 MB in 4 KB pages is 8,192 faults. Far fewer: the kernel gives this process
  // huge pages for anonymous memory (transparent_hugepage=always), and there is no
  // first-touch cost here to remove.
  if (before < 2000) GTEST_SKIP() << "only " << before << " faults for 32 MB of fresh memory: huge pages";

  auto r = PrefaultHeap(size_t{64} << 20);
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  EXPECT_EQ(r->bytes, size_t{64} << 20);
  EXPECT_GT(r->minor_faults, 8000) << "64 MB of 4 KB pages were touched";

  const long after = FaultsOfA32MbWorkingSet();
  std::printf("faults for a 32 MB working set: %ld before the prefault, %ld after\n", before, after);
  // A few hundred at most: the heap's bookkeeping, and the test's own vector.
  EXPECT_LT(after, before / 20) << before << " before";
}

TEST(HeapPrefault, ZeroChangesNothingAndTooMuchIsRefused) {
  auto none = PrefaultHeap(0);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->bytes, 0u);
  EXPECT_FALSE(PrefaultHeap(size_t{2} << 30).ok());
}

}  // namespace
}  // namespace tessera
