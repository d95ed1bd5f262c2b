#pragma once
// The GPU warp ("gl"): the polar model as a texture, mapped onto the Cartesian grid
// by a fragment shader (docs/models.md §3, paper 000 §IV), headless through EglContext.
//
// Each model is uploaded as one R32F texture (x: radial cell, y: beam, in the model's
// beam order), only as wide as its informative cells (rounded up to a power of two).
// One fragment per Cartesian cell computes the cell centre's (theta, rho) in the
// sensor frame and samples the texture:
//   - GlFilter::kTexture, the paper's texture mapping: the log-ratios with a full mip
//     chain (glGenerateMipmap), sampled by textureGrad with the analytic Jacobian of
//     the Cartesian-to-polar map (eq. 27: d(rho) = dx, d(theta) = dx/rho), so the GPU
//     picks lambda = log2(nu) and blends the two nearest mip levels (trilinear),
//     anisotropically where GL_EXT/ARB_texture_filter_anisotropic is there; bilinear
//     (eq. 24-25) in magnification.
//   - GlFilter::kBox (default): the cell's footprint as a polar rectangle, dx wide
//     across the beams and along them, integrated like CpuWarp: per beam the angular
//     overlap of the footprint, times the exact radial integral. The texture holds per
//     beam the cumulative sums C[k] of its cells (texelFetch, interpolated in the
//     shader), so a box of any width costs two look-ups per end. No mip chain: near
//     the sensor, where a cell spans many beams, the beams are summed in a loop (up
//     to 1,024).
// Texture mapping smears a piecewise-constant model: the bilinear tent is two texels
// wide, so the hit cell of a Dirac model bleeds into its neighbours, and trilinear mip
// levels average over 2^lambda texels in both directions although only the angular
// one is minified near the sensor. The box filter reproduces area fractions; docs/gpu.md
// gives the measured errors of both against the exact overlay.
//
// Cells whose square cannot meet the field of view, or lie beyond the informative
// range, are written as exactly 0 (an explicit test, not the filter's border).
//
// Two ways to use it:
//   - warp() (WarpBackend): renders into a float framebuffer sized to the patch (tiled
//     when larger than the GPU allows) and reads it back with glReadPixels.
//   - setGrid() / accumulate() / accumulateBatch() / readBack() / startReadBack(): a
//     persistent R32F grid on the GPU to which each model is added with additive
//     blending (glBlendFunc(GL_ONE, GL_ONE)), and clamped after it with
//     GlGridClamp::kPerModel; only the read-backs copy to the host. This is the "grid
//     kept on the GPU" path (docs/gpu.md, "Batches into the grid kept on the GPU").
// All calls make the context current on the calling thread first.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "fusion/EglContext.h"
#include "fusion/ResidentGrid.h"
#include "fusion/WarpBackend.h"

namespace tessera {

enum class GlFilter {
  kBox,      // footprint-exact box filter (area fractions), default
  kTexture,  // the paper's bilinear + trilinear mipmapping (anisotropic where available)
};

// One model of a batch and where it was taken (the model must outlive the call).
using GlPosedModel = PosedModel;

// What the grid kept on the GPU does after each model it adds.
enum class GlGridClamp {
  kNone,      // nothing: the grid is the plain sum
  kPerModel,  // its cells clamped to +-clamp_log_odds after every model, as WorldGrid::addRuns
};

// How a batch clamped after every model (GlGridClamp::kPerModel, box filter) is drawn.
enum class GlBatchKernel {
  // kCompute on a GPU whose context has GL 4.3, else kFragment. On Mesa's software
  // renderer kFragment: there the dispatch is slower (docs/gpu.md, "Batches").
  kAuto,
  kFragment,  // three draws a model: its quad added by blending, then GL_MIN and GL_MAX
  kCompute,   // one dispatch a batch: each cell loaded once, every model added and clamped, stored once
};

struct GlWarpOptions {
  GlFilter filter = GlFilter::kBox;
  GlGridClamp grid_clamp = GlGridClamp::kNone;
  GlBatchKernel batch_kernel = GlBatchKernel::kAuto;
  float clamp_log_odds = 7.0f;  // kPerModel: the limit (GridFuserOptions' default)
  float max_anisotropy = 16.0f;  // kTexture: cap of anisotropic filtering (1: off)
  int max_tile_cells = 4096;     // warp(): largest framebuffer side; larger patches are tiled
  Status validate() const;
};

class GlWarp final : public WarpBackend, public ResidentGrid {
 public:
  // Compiles the shaders and creates the GL objects in `context` (which must outlive
  // the GlWarp). Failures: kInvalidArgument (options), kEnvironment (GL).
  static Expected<std::unique_ptr<GlWarp>> Create(EglContext& context, GlWarpOptions options = {});
  // Same, with a context of its own (for the backend factory).
  static Expected<std::unique_ptr<GlWarp>> Create(const EglContextOptions& context_options,
                                                  GlWarpOptions options = {});
  ~GlWarp() override;
  GlWarp(const GlWarp&) = delete;
  GlWarp& operator=(const GlWarp&) = delete;

  // The factory's names (fusion/WarpBackendFactory.h): "gl" (box) or "gl-texture".
  std::string_view name() const override { return options_.filter == GlFilter::kBox ? "gl" : "gl-texture"; }
  // The context's device and renderer and the batch kernel in use.
  std::string description() const override;
  Status warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) override;

  // The persistent grid: `region` at `cell_m`, all 0. At most the GPU's largest texture
  // per side (kOutOfRange otherwise). Replaces any previous grid.
  Status setGrid(const CellBounds& region, double cell_m);
  // Adds the model's update to the grid (cells outside the grid are dropped). Does not
  // wait for the GPU. Returns the grid cells it may have changed (the model's footprint
  // within the grid; empty when none): what a caller reads back to publish the change.
  Expected<CellBounds> accumulate(const PolarModel& model, const Pose2& T_world_sensor);
  // Adds the models in order, as accumulate() one by one would, and returns per model
  // the cells it may have changed. Box filter: one upload (the cumulative sums of up to
  // 64 models as layers of one array texture, through an orphaned pixel buffer) and one
  // draw of their coverage triangles per 64 models (with GlGridClamp::kPerModel three
  // draws a model, its add and its clamp, since a clamp must come between two models,
  // or one compute dispatch: GlBatchKernel). Texture
  // filter: one draw a model (its mip chain is its own). Every model is checked
  // first: a refused batch draws nothing.
  Expected<std::vector<CellBounds>> accumulateBatch(std::span<const GlPosedModel> models);
  // Copies out.region (inside the grid; out sized by the caller, out.cell_m the grid's)
  // to the host. Waits for the GPU.
  Status readBack(GridPatch& out);
  // Read-back without a stall: queues the copy of each region (inside the grid) into a
  // pixel buffer behind the draws so far and returns; draws made after it do not reach
  // what it copies. finishReadBack() waits for the copy (a fence) and returns the
  // regions' values, in order. One read-back is pending at a time (kInvalidArgument for
  // a second start, or a finish with none); setGrid and clearGrid drop a pending one.
  Status startReadBack(std::span<const CellBounds> regions);
  Expected<std::vector<GridPatch>> finishReadBack();
  bool readBackPending() const;
  // Zeroes the grid.
  Status clearGrid();
  // Waits until the GPU has done everything asked so far (for timing).
  Status finish();

  // ResidentGrid (fusion/ResidentGrid.h), over the grid above: loadGrid is setGrid
  // plus writeCells, addModels is accumulateBatch (kInvalidArgument unless
  // GlGridClamp::kPerModel), readCells a read-back through a pixel buffer.
  ResidentGrid* residentGrid() override { return this; }
  Status loadGrid(const GridPatch& initial) override;
  // A copy on the GPU between two textures (glBlitFramebuffer, same size, nearest: the
  // values unchanged), the second allocated at the first move and kept.
  Status moveGrid(const CellBounds& region) override;
  CellBounds gridRegion() const override;
  float clampLogOdds() const override { return options_.clamp_log_odds; }
  Expected<std::vector<CellBounds>> addModels(std::span<const PosedModel> models) override;
  Status writeCells(const GridPatch& values) override;
  Expected<std::vector<GridPatch>> readCells(std::span<const CellBounds> regions) override;
  Status startReadCells(std::span<const CellBounds> regions) override { return startReadBack(regions); }
  Expected<std::vector<GridPatch>> finishReadCells() override { return finishReadBack(); }

  const EglContext& context() const { return *context_; }
  bool anisotropic() const;
  // The kernel batches clamped after every model take (kAuto resolved).
  GlBatchKernel batchKernel() const;

 private:
  struct Gl;
  GlWarp(EglContext& context, GlWarpOptions options);
  Status init();
  void dropPendingReadBack();  // with the context current
  Status upload(const PolarModel& model);
  // Draws the model into the bound framebuffer's viewport, whose cell (0, 0) is world
  // cell (min_x, min_y).
  void draw(const PolarModel& model, const Pose2& T_world_sensor, int64_t min_x, int64_t min_y, double cell_m);
  // Cells the uploaded model can touch (its sector's bounding box, a cell of margin).
  CellBounds footprint(const PolarModel& model, const Pose2& T_world_sensor, double cell_m) const;

  std::unique_ptr<EglContext> owned_context_;  // declared first: destroyed after the GL objects
  EglContext* context_;
  GlWarpOptions options_;
  std::unique_ptr<Gl> gl_;
};

}  // namespace tessera
