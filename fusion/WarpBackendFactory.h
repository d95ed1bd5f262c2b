#pragma once
// Warp backends by name, for the fusion service, the benchmarks and the shared
// test suite (tests/fusion/WarpBackendSuiteTest.cc runs over AllWarpBackendKinds()).
#include <memory>
#include <string_view>
#include <vector>

#include "core/Expected.h"
#include "fusion/GlWarp.h"
#include "fusion/WarpBackend.h"
#include "fusion/cpu/SimdLevel.h"

namespace tessera {

enum class WarpBackendKind {
  kExact,     // ExactOverlayWarp: the map-overlay reference
  kSampling,  // SamplingWarp: adaptive sampling (eq. 21)
  kLine,      // LineWarp: DDA along each beam, summed
  kCpu,       // CpuWarp: the CPU fast path
  kGl,        // GlWarp, GlFilter::kBox: EGL/OpenGL, the footprint-exact box filter
  kGlTexture, // GlWarp, GlFilter::kTexture: the paper's trilinear mipmapped texture mapping
};

// "exact", "sampling", "line", "cpu", "gl", "gl-texture"; anything else is kInvalidArgument.
Expected<WarpBackendKind> ParseWarpBackendKind(std::string_view name);
std::string_view ToString(WarpBackendKind kind);
// Every kind, in declaration order.
std::vector<WarpBackendKind> AllWarpBackendKinds();
// gl and gl-texture: GlWarp, which also keeps a grid on the GPU (fusion/GlWarp.h).
bool IsGlBackend(WarpBackendKind kind);
// What a backend is built with beyond its kind.
struct WarpBackendSettings {
  cpu::SimdLevel cpu_simd = cpu::SimdLevel::kBest;  // cpu: its row kernels' instruction set
  // gl, gl-texture: whether the grid kept on the GPU clamps after every model (what a
  // GridFuser with GridResidence::kBackend needs), and to what.
  GlGridClamp gl_grid_clamp = GlGridClamp::kNone;
  float gl_clamp_log_odds = 7.0f;
  GlBatchKernel gl_batch_kernel = GlBatchKernel::kAuto;  // gl: batches clamped after every model
};

// Fails with kEnvironment when the backend cannot run here (not built, no EGL device,
// a cpu_simd level this CPU lacks).
Expected<std::unique_ptr<WarpBackend>> MakeWarpBackend(WarpBackendKind kind, const WarpBackendSettings& settings = {});

}  // namespace tessera
