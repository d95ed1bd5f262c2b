#include "fusion/cpu/SimdLevel.h"

namespace tessera::cpu {

bool SimdLevelSupported(SimdLevel level) {
  switch (level) {
    case SimdLevel::kBest:
    case SimdLevel::kSse2:
      return true;
#if defined(__x86_64__)
    case SimdLevel::kAvx2:
      return __builtin_cpu_supports("avx2");
    case SimdLevel::kAvx512:
      // The kernel uses AVX-512F alone; AVX2 for its 8-float gathers.
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2");
#else
    case SimdLevel::kAvx2:
    case SimdLevel::kAvx512:
      return false;
#endif
  }
  return false;
}

SimdLevel ResolveSimdLevel(SimdLevel level) {
  if (level != SimdLevel::kBest) return level;
  if (SimdLevelSupported(SimdLevel::kAvx512)) return SimdLevel::kAvx512;
  if (SimdLevelSupported(SimdLevel::kAvx2)) return SimdLevel::kAvx2;
  return SimdLevel::kSse2;
}

std::string_view SimdLevelName(SimdLevel level) {
  switch (level) {
    case SimdLevel::kBest:
      return "best";
    case SimdLevel::kSse2:
      return "sse2";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "?";
}

std::optional<SimdLevel> ParseSimdLevel(std::string_view name) {
  for (const SimdLevel l : {SimdLevel::kBest, SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512})
    if (name == SimdLevelName(l)) return l;
  return std::nullopt;
}

}  // namespace tessera::cpu
