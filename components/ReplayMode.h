#pragma once
// How a recorded source (a CARMEN log, a depth sequence) is replayed.
namespace tessera {

enum class ReplayMode {
  kFast,      // as fast as fusion takes it: paced by the writer's back-pressure
  kRecorded,  // at the recorded rate (the readings' stamps)
};

}  // namespace tessera
