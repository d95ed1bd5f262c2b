#pragma once
// The fusion service's lane policy: how many warp backends GridFuser::fuseBatch
// gets, and how each is set up.
#include <memory>
#include <vector>

#include "core/Expected.h"
#include "fusion/WarpBackend.h"
#include "fusion/WarpBackendFactory.h"

namespace tessera {

// One backend per lane. `lanes` 0: one per hardware thread. gl has one context,
// bound to the fusing thread: always one lane. cpu lanes warp on one thread each,
// since the lanes already fill the cores (its results do not depend on its thread
// count). Fails as MakeWarpBackend does.
Expected<std::vector<std::unique_ptr<WarpBackend>>> MakeFusionLanes(WarpBackendKind kind, int lanes,
                                                                    const WarpBackendSettings& settings = {});

}  // namespace tessera
