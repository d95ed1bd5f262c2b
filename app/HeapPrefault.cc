#include "app/HeapPrefault.h"

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdlib>
#include <string>
#include <vector>

namespace tessera {

long ProcessMinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

Expected<HeapPrefaultReport> PrefaultHeap(size_t bytes) {
  HeapPrefaultReport r;
  if (bytes == 0) return r;
  constexpr size_t kMaxBytes = size_t{1} << 30;
  if (bytes > kMaxBytes)
    return MakeError(ErrorKind::kInvalidArgument, "heap prefault of " + std::to_string(bytes >> 20) +
                                                      " MB is above the 1024 MB this allows");
  const auto t0 = std::chrono::steady_clock::now();
  const long f0 = ProcessMinorFaults();
  // mallopt returns 1 on success, 0 on a value it refuses.
  const int trim = static_cast<int>(std::min<size_t>(INT_MAX, bytes + (size_t{64} << 20)));
  if (mallopt(M_ARENA_MAX, 1) != 1 || mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, trim) != 1)
    return MakeError(ErrorKind::kEnvironment, "glibc refused the malloc settings for the heap prefault (mallopt)");
  // Blocks of 1 MB: below the mmap threshold, so they come from the heap and
  // coalesce into its top when freed.
  constexpr size_t kBlock = size_t{1} << 20;
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  std::vector<char*> blocks;
  blocks.reserve(bytes / kBlock + 1);
  for (size_t done = 0; done < bytes; done += kBlock) {
    auto* b = static_cast<char*>(std::malloc(kBlock));
    if (b == nullptr) break;  // less memory than asked for: fault in what there is
    // volatile: the writes are the point, the compiler must not drop them.
    for (size_t off = 0; off < kBlock; off += page) static_cast<volatile char*>(b)[off] = 0;
    blocks.push_back(b);
  }
  for (auto it = blocks.rbegin(); it != blocks.rend(); ++it) std::free(*it);
  r.bytes = blocks.size() * kBlock;
  r.minor_faults = ProcessMinorFaults() - f0;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace tessera
