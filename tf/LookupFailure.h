#pragma once
// Why a transform lookup found no transform, for callers that count or wait by reason
// (a stamp in the future may still arrive; one too old never will).
namespace tessera {

enum class LookupFailure {
  kUnknownFrame,   // no transform names the frame
  kNoPath,         // both frames are known, in trees that do not meet
  kStampTooOld,    // before a link's oldest sample (dropped, or never received)
  kStampInFuture,  // after a link's newest sample: extrapolation is refused
  kGap,            // between two samples further apart than max_gap_s
};

const char* ToString(LookupFailure failure);

}  // namespace tessera
