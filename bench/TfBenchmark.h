#pragma once
// `bench tf`: the cost of one transform lookup (tf/TransformBuffer.h) in a robot-sized
// tree, the lookup every scan makes for its T_world_sensor. Figures: docs/tf.md.
//
// The tree: map -> odom -> base_link, then a 4-ary tree of frames under base_link
// (arms and their joints, depth 4), `frames` in all. Every link with children is
// dynamic, with history_s of samples at publish_hz (as a joint state publisher feeds
// tf); the leaves are sensor mounts, static. Each lookup is timed on its own, at a
// random stamp in the history and between random frames (fixed seed), in two kinds:
// per scan (map <- a random leaf, the scan's lookup) and between any two frames.
#include <cstdint>
#include <nlohmann/json.hpp>

#include "core/Expected.h"

namespace tessera {

struct TfBenchmarkOptions {
  int frames = 100;
  int lookups = 100000;  // of each kind
  double history_s = 10.0;
  double publish_hz = 50.0;
  uint64_t seed = 1;
  Status validate() const;
};

// The report: the tree's shape, and per kind of lookup the median and p99 ns (each
// lookup timed with the monotonic clock, whose own cost of some tens of ns is in the
// figures) and the lookups that failed (none in a correct buffer).
Expected<nlohmann::json> RunTfBenchmark(const TfBenchmarkOptions& o);

}  // namespace tessera
