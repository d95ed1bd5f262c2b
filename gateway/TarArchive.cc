#include "gateway/TarArchive.h"

#include <cstdio>
#include <cstring>

namespace tessera {

namespace {

constexpr size_t kBlock = 512;

// `value` as `width - 1` octal digits and a NUL, the ustar way.
void Octal(char* field, size_t width, uint64_t value) {
  std::snprintf(field, width, "%0*llo", static_cast<int>(width - 1), static_cast<unsigned long long>(value));
}

}  // namespace

Status TarArchive::add(std::string_view name, std::string_view bytes, int64_t mtime_unix_s) {
  if (name.empty() || name.size() >= 100 || name.find('/') != std::string_view::npos ||
      name.find('\0') != std::string_view::npos)
    return MakeError(ErrorKind::kInvalidArgument, "tar member name must have 1..99 bytes, no '/' and no NUL");
  if (bytes.size() >= (uint64_t{1} << 33)) return MakeError(ErrorKind::kInvalidArgument, "tar member of 8 GiB or more");
  char h[kBlock] = {};
  std::memcpy(h, name.data(), name.size());                     // name
  Octal(h + 100, 8, 0644);                                      // mode
  Octal(h + 108, 8, 0);                                         // uid
  Octal(h + 116, 8, 0);                                         // gid
  Octal(h + 124, 12, bytes.size());                             // size
  Octal(h + 136, 12, static_cast<uint64_t>(mtime_unix_s < 0 ? 0 : mtime_unix_s));  // mtime
  std::memset(h + 148, ' ', 8);                                 // checksum: spaces while summing
  h[156] = '0';                                                 // a regular file
  std::memcpy(h + 257, "ustar", 6);                             // magic, with its NUL
  std::memcpy(h + 263, "00", 2);                                // version
  unsigned sum = 0;
  for (unsigned char c : h) sum += c;
  std::snprintf(h + 148, 8, "%06o", sum);  // six digits, a NUL, and the space left in place
  h[155] = ' ';
  data_.append(h, kBlock);
  data_.append(bytes);
  data_.append((kBlock - bytes.size() % kBlock) % kBlock, '\0');
  return OkStatus();
}

std::string TarArchive::finish() const {
  std::string out = data_;
  out.append(2 * kBlock, '\0');
  return out;
}

}  // namespace tessera
