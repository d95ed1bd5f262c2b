#pragma once
// Why fusion rejected a sensor's sample, for its status (idl/Status.idl's
// samples_rejected_*): a small fixed set, so a dashboard can plot them by reason
// without a label per error message.
#include <cstddef>
#include <cstdint>

#include "core/Expected.h"

namespace tessera {

enum class RejectReason : uint8_t {
  kUndecodable,  // the payload did not decode into a model
  kInvalid,      // a value outside its domain: pose, stamp, beams, radial cells, footprint, NaN updates
  kOutOfOrder,   // the sequence or stamp rules against the sensor's last fused sample (docs/reliability.md)
  kOther,        // anything else (a warp backend's failure)
};
inline constexpr size_t kRejectReasons = 4;

// "undecodable", "invalid", "out_of_order", "other".
inline const char* ToString(RejectReason reason) {
  switch (reason) {
    case RejectReason::kUndecodable:
      return "undecodable";
    case RejectReason::kInvalid:
      return "invalid";
    case RejectReason::kOutOfOrder:
      return "out_of_order";
    case RejectReason::kOther:
      return "other";
  }
  return "other";
}

// A fuse-time rejection's reason. broke_order_rules: the fuser counted it against
// the sequence or stamp rules (GridFuser's SensorCounters out_of_order or bad_stamp
// moved), which its ErrorKind alone does not tell (a stamp too far ahead is
// kOutOfRange like a pose off the world; a warp's internal mismatch is kInconsistent
// like a repeated sequence).
inline RejectReason ClassifyFuseRejection(const Error& error, bool broke_order_rules) {
  if (broke_order_rules) return RejectReason::kOutOfOrder;
  if (error.kind == ErrorKind::kInvalidArgument || error.kind == ErrorKind::kOutOfRange) return RejectReason::kInvalid;
  return RejectReason::kOther;
}

}  // namespace tessera
