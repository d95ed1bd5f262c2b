// The row walk for AVX-512: 8 cells at once (LaneWalk.h). Built with -mavx512f
// -ffp-contract=off (fusion/CMakeLists.txt); runs only where
// SimdLevelSupported(kAvx512). The 8-float gathers are AVX2 instructions.
#if defined(__x86_64__)
#include <immintrin.h>
#endif

// GCC 12's AVX-512 intrinsics (min, max, roundscale, cvtt) start from
// _mm512_undefined_*(), which its own -Wuninitialized then reports at every use.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <cstdint>

#include "fusion/cpu/LaneTables.h"

namespace tessera::cpu {
#if defined(__x86_64__)
namespace {

#include "fusion/cpu/LaneWalk.h"

struct Avx512 {
  using D = __m512d;
  using M = __mmask8;
  using I = __m256i;
  static constexpr int kWidth = 8;
  static D set(double v) { return _mm512_set1_pd(v); }
  static D iota() { return _mm512_set_pd(7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0); }
  static D add(D a, D b) { return _mm512_add_pd(a, b); }
  static D sub(D a, D b) { return _mm512_sub_pd(a, b); }
  static D mul(D a, D b) { return _mm512_mul_pd(a, b); }
  static D div(D a, D b) { return _mm512_div_pd(a, b); }
  static D min(D a, D b) { return _mm512_min_pd(a, b); }
  static D max(D a, D b) { return _mm512_max_pd(a, b); }
  static D sqrt(D a) { return _mm512_sqrt_pd(a); }
  static D floor(D a) { return _mm512_roundscale_pd(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
  static D neg(D a) {
    return _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), _mm512_set1_epi64(INT64_MIN)));
  }
  static D abs(D a) { return _mm512_abs_pd(a); }
  static M lt(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
  static M le(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
  static M gt(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
  static M ge(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_GE_OQ); }
  static M mand(M a, M b) { return static_cast<M>(a & b); }
  static M mor(M a, M b) { return static_cast<M>(a | b); }
  static M mandnot(M a, M b) { return static_cast<M>(a & ~b); }
  static bool none(M m) { return m == 0; }
  static bool all(M m) { return m == 0xFF; }
  static M firstN(int n) { return static_cast<M>((1u << n) - 1u); }
  static D sel(M m, D a, D b) { return _mm512_mask_blend_pd(m, b, a); }
  static I index(D a) { return _mm512_cvttpd_epi32(a); }
  // The masked gathers with a zero source: the plain ones start from an undefined
  // register, which GCC 12 warns of.
  static D gather(const double* base, I i) { return _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, i, base, 8); }
  // Two adjacent floats per lane: one 64-bit gather at a float index.
  static void pair(const float* base, I at, M active, D& v0, D& v1) {
    const __m512i v = _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), active, at, base, 4);
    v0 = _mm512_cvtps_pd(_mm256_castsi256_ps(_mm512_cvtepi64_epi32(v)));
    v1 = _mm512_cvtps_pd(_mm256_castsi256_ps(_mm512_cvtepi64_epi32(_mm512_srli_epi64(v, 32))));
  }
  static void storeD(double* dst, D v) { _mm512_storeu_pd(dst, v); }
  static void store(float* dst, D v, int n) {
    const __m256 f = _mm512_cvtpd_ps(v);
    if (n == kWidth) {
      _mm256_storeu_ps(dst, f);
      return;
    }
    alignas(32) float tmp[kWidth];
    _mm256_store_ps(tmp, f);
    for (int k = 0; k < n; ++k) dst[k] = tmp[k];
  }
};

}  // namespace

void FillRowAvx512(const LaneRow& row) { lane_walk::Walk<Avx512>{*row.tables}.fill(row); }
#else
// Not an x86-64 build: SimdLevelSupported() never selects this level.
void FillRowAvx512(const LaneRow& row) { row.scalar(row.walk, row.r, row.begin, row.end, row.dst); }
#endif

}  // namespace tessera::cpu
