#pragma once
// Broken invariants stop the process with the failed condition and its place.
#include <cstdio>
#include <cstdlib>

#define TESSERA_CHECK(cond)                                                              \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: invariant broken: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)
