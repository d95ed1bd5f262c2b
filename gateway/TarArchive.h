#pragma once
// A POSIX ustar archive of in-memory files (pure): what /map.tar sends, map.yaml and
// map.pgm of one map version as one download, extracted by any tar.
//
// Hand-written rather than libarchive: a ustar member is one 512-byte header (name,
// octal size and mtime, a checksum of the header's bytes) and its bytes padded to 512,
// the archive ends with two zero blocks; a library of every archive format and
// compressor for two small files would be the larger risk.
#include <cstdint>
#include <string>
#include <string_view>

#include "core/Expected.h"

namespace tessera {

class TarArchive {
 public:
  // Appends a regular file (mode 0644, owner 0). kInvalidArgument for an empty name,
  // one of 100 bytes or more, one with a '/' or a NUL, or a file of 8 GiB or more.
  Status add(std::string_view name, std::string_view bytes, int64_t mtime_unix_s);
  // The archive: the members so far and the end-of-archive blocks.
  std::string finish() const;

 private:
  std::string data_;
};

}  // namespace tessera
