#pragma once
// Faults in the heap a service's hot path will use, before its first sample.
//
// A first touch of a page is slow, and fusion's first second with many new sensors
// takes thousands of them (the decoders' dense models, the lanes' tables, DDS
// buffers): its slowest second, and the whole-run p99's tail (figures in
// docs/fusion.md, "Where the tail of the latency is"). The usual real-time practice,
// done with glibc's knobs (mallopt, no locking):
//  - one malloc arena for every thread (M_ARENA_MAX 1), so that the lanes' and DDS's
//    threads allocate from the heap faulted in here, not from arenas of their own;
//  - blocks up to 32 MB (glibc's largest M_MMAP_THRESHOLD) from the heap, not from a
//    fresh mmap each, and freed memory kept (M_TRIM_THRESHOLD above the size);
//  - then `bytes` allocated, a byte written per page, and freed again: it stays in
//    the heap, resident, for later allocations to reuse without a fault.
// Call it first thing in main's role, before threads exist. glibc only; the memory
// is resident but not locked (mlockall needs CAP_IPC_LOCK, which containers lack).
#include <cstddef>

#include "core/Expected.h"

namespace tessera {

struct HeapPrefaultReport {
  size_t bytes = 0;          // faulted in and left in the heap
  long minor_faults = 0;     // the process's minor faults while doing it (getrusage)
  double seconds = 0.0;      // how long it took
};

// bytes == 0 changes nothing and reports zeros.
Expected<HeapPrefaultReport> PrefaultHeap(size_t bytes);

// The process's minor page faults so far (getrusage).
long ProcessMinorFaults();

}  // namespace tessera
