// The row walk for AVX2: 4 cells at once (LaneWalk.h). Built with -mavx2
// -ffp-contract=off (fusion/CMakeLists.txt); runs only where SimdLevelSupported(kAvx2).
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <cstdint>

#include "fusion/cpu/LaneTables.h"

namespace tessera::cpu {
#if defined(__x86_64__)
namespace {

#include "fusion/cpu/LaneWalk.h"

struct Avx2 {
  using D = __m256d;
  using M = __m256d;  // all-ones lanes
  using I = __m128i;
  static constexpr int kWidth = 4;
  static D set(double v) { return _mm256_set1_pd(v); }
  static D iota() { return _mm256_set_pd(3.0, 2.0, 1.0, 0.0); }
  static D add(D a, D b) { return _mm256_add_pd(a, b); }
  static D sub(D a, D b) { return _mm256_sub_pd(a, b); }
  static D mul(D a, D b) { return _mm256_mul_pd(a, b); }
  static D div(D a, D b) { return _mm256_div_pd(a, b); }
  static D min(D a, D b) { return _mm256_min_pd(a, b); }
  static D max(D a, D b) { return _mm256_max_pd(a, b); }
  static D sqrt(D a) { return _mm256_sqrt_pd(a); }
  static D floor(D a) { return _mm256_floor_pd(a); }
  static D neg(D a) { return _mm256_xor_pd(a, _mm256_set1_pd(-0.0)); }
  static D abs(D a) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), a); }
  static M lt(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
  static M le(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
  static M gt(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
  static M ge(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_GE_OQ); }
  static M mand(M a, M b) { return _mm256_and_pd(a, b); }
  static M mor(M a, M b) { return _mm256_or_pd(a, b); }
  static M mandnot(M a, M b) { return _mm256_andnot_pd(b, a); }  // a and not b
  static bool none(M m) { return _mm256_movemask_pd(m) == 0; }
  static bool all(M m) { return _mm256_movemask_pd(m) == 0xF; }
  static M firstN(int n) { return _mm256_cmp_pd(iota(), _mm256_set1_pd(static_cast<double>(n)), _CMP_LT_OQ); }
  static D sel(M m, D a, D b) { return _mm256_blendv_pd(b, a, m); }
  static I index(D a) { return _mm256_cvttpd_epi32(a); }
  // The masked gathers with a zero source: the plain ones start from an undefined
  // register, which GCC 12 warns of.
  static D gather(const double* base, I i) {
    return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, i, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
  }
  // 64 bits per lane (scale 8 for spans, 4 for a float index), split into its halves.
  static __m256i gather64(const void* base, I i, M active, int scale_is_4) {
    const __m256i ones = _mm256_castpd_si256(active);
    return scale_is_4 ? _mm256_mask_i32gather_epi64(_mm256_setzero_si256(), static_cast<const long long*>(base), i, ones, 4)
                      : _mm256_mask_i32gather_epi64(_mm256_setzero_si256(), static_cast<const long long*>(base), i, ones, 8);
  }
  // Lanes' low 32-bit halves into the low 128 bits, high halves into the high ones.
  static __m256i halves(__m256i v) { return _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7)); }
  static void pair(const float* base, I at, M active, D& v0, D& v1) {
    const __m256i h = halves(gather64(base, at, active, 1));
    v0 = _mm256_cvtps_pd(_mm_castsi128_ps(_mm256_castsi256_si128(h)));
    v1 = _mm256_cvtps_pd(_mm_castsi128_ps(_mm256_extracti128_si256(h, 1)));
  }
  static void storeD(double* dst, D v) { _mm256_storeu_pd(dst, v); }
  static void store(float* dst, D v, int n) {
    const __m128 f = _mm256_cvtpd_ps(v);
    if (n == kWidth) {
      _mm_storeu_ps(dst, f);
      return;
    }
    alignas(16) float tmp[kWidth];
    _mm_store_ps(tmp, f);
    for (int k = 0; k < n; ++k) dst[k] = tmp[k];
  }
};

}  // namespace

void FillRowAvx2(const LaneRow& row) { lane_walk::Walk<Avx2>{*row.tables}.fill(row); }
#else
// Not an x86-64 build: SimdLevelSupported() never selects this level.
void FillRowAvx2(const LaneRow& row) { row.scalar(row.walk, row.r, row.begin, row.end, row.dst); }
#endif

}  // namespace tessera::cpu
