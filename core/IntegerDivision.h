#pragma once
// Integer division rounded towards negative or positive infinity: world cell, chunk
// and tile indices are signed, and C++'s `/` rounds towards zero, which would put
// cell -1 in chunk 0.
#include <cstdint>

namespace tessera {

// floor(a / b) for b != 0.
constexpr int64_t FloorDiv(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

// ceil(a / b) for b != 0.
constexpr int64_t CeilDiv(int64_t a, int64_t b) { return -FloorDiv(-a, b); }

}  // namespace tessera
