#include "core/Expected.h"

namespace tessera {

const char* ToString(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kInvalidArgument: return "invalid argument";
    case ErrorKind::kParse: return "parse error";
    case ErrorKind::kInconsistent: return "inconsistent";
    case ErrorKind::kOutOfRange: return "out of range";
    case ErrorKind::kIo: return "I/O error";
    case ErrorKind::kEnvironment: return "environment";
  }
  return "unknown";
}

std::string Error::ToString() const { return std::string(tessera::ToString(kind)) + ": " + message; }

}  // namespace tessera
