#pragma once
// The instruction-set levels the CPU warp's row kernels are built for, and which of
// them the CPU at hand runs. kSse2 is the x86-64 baseline (the scalar row walk, in
// SSE2 registers); kAvx2 and kAvx512 walk 4 and 8 cells of a row at once.
#include <optional>
#include <string_view>

namespace tessera::cpu {

enum class SimdLevel {
  kBest,    // the widest level this CPU supports
  kSse2,
  kAvx2,
  kAvx512,
};

// Whether this CPU (and this build) can run `level` (kBest: always).
bool SimdLevelSupported(SimdLevel level);
// kBest resolved for this CPU; other levels unchanged.
SimdLevel ResolveSimdLevel(SimdLevel level);
std::string_view SimdLevelName(SimdLevel level);
// "best", "sse2", "avx2", "avx512".
std::optional<SimdLevel> ParseSimdLevel(std::string_view name);

}  // namespace tessera::cpu
