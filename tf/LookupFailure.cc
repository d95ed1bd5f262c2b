#include "tf/LookupFailure.h"

namespace tessera {

const char* ToString(LookupFailure failure) {
  switch (failure) {
    case LookupFailure::kUnknownFrame:
      return "unknown frame";
    case LookupFailure::kNoPath:
      return "no path";
    case LookupFailure::kStampTooOld:
      return "stamp too old";
    case LookupFailure::kStampInFuture:
      return "stamp in the future";
    case LookupFailure::kGap:
      return "gap";
  }
  return "unknown";
}

}  // namespace tessera
