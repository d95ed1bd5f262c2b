#pragma once
// `bench warp --batch N` for the gl backends: the amortised cost of one model when
// models are added in batches of N into a grid kept on the GPU (GlWarp's setGrid /
// accumulate / readBack), the read-back of the changed chunks included.
//
// Definitions (docs/gpu.md, "Batches into the grid kept on the GPU"):
//   - The grid: clamped to +-7 after every model (GlGridClamp::kPerModel, fusion's
//     rule), or not (kNone); width_m x height_m at cell_m, placed once centred on the first scan's
//     sensor and placed again (untimed: setGrid, then glFinish) when a batch's first
//     sensor pose lies more than a quarter of the grid from its centre, as a rolling
//     window moves by whole cells.
//   - One batch: the next N scans of the log as Dirac models (built untimed, before the
//     batch), added by one GlWarp::accumulateBatch (box filter: one upload and one
//     instanced draw per 64 models; texture filter: a draw a model); then the previous
//     batch's read-back is collected (its copy ran behind these draws) and this
//     batch's is started: every 64 x 64 world chunk that the union of the batch's
//     changed bounds touches, into a pixel buffer (GlWarp::startReadBack), as fusion
//     would pipeline it. The last one is collected after the last batch. Before the
//     first, that batch is drawn and read back once untimed, and the grid cleared
//     (drivers compile shaders at their first draw).
//   - per_model_ms: the timed sections' wall time (batches and collections, not the
//     models' building or the grid's placing) over the models of the timed batches;
//     cpu_ms_per_model the process CPU time of the same (llvmpipe's threads included).
//     A last batch shorter than N is not run.
#include <vector>

#include "bench/WarpBenchmark.h"
#include "core/Expected.h"
#include "fusion/GlWarp.h"
#include "fusion/WarpBackendFactory.h"

namespace tessera {

struct ResidentBatchResult {
  int batches = 0;                    // timed batches
  double per_model_ms = 0.0;          // amortised wall time a model
  double cpu_ms_per_model = 0.0;      // amortised process CPU time a model
  double chunks_per_batch_mean = 0.0; // 64 x 64 chunks read back per batch
  int grid_placements = 0;            // setGrid calls (the first included)
  GlBatchKernel kernel = GlBatchKernel::kFragment;  // what the clamped batches ran on
};

// `kind` must be gl or gl-texture (kInvalidArgument otherwise); kEnvironment when GL
// cannot start or a GL call fails; kInvalidArgument for o.batch < 1 or a log that
// cannot be opened ("--log: ..."). The log's scans are o.scans from its start, models
// as RunWarpBenchmark builds them (DiracModelOptions' defaults).
// `clamp`: what the grid does after each model (fusion clamps after every model,
// GlGridClamp::kPerModel at +-7; kNone shows what the clamp's draws cost).
Expected<ResidentBatchResult> RunResidentBatches(const WarpBenchmarkOptions& o, WarpBackendKind kind,
                                                 GlGridClamp clamp = GlGridClamp::kPerModel);

}  // namespace tessera
