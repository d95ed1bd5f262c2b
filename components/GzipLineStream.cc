#include "components/GzipLineStream.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "core/Check.h"

namespace tessera {
namespace {

constexpr size_t kReadChunkBytes = size_t{256} << 10;

const char* FileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a plain file";
}

}  // namespace

void GzipLineStream::GzCloser::operator()(gzFile_s* file) const {
  if (file != nullptr) gzclose(file);
}

GzipLineStream::GzipLineStream(std::string path, std::string what, size_t max_line_bytes, gzFile_s* file)
    : path_(std::move(path)),
      what_(std::move(what)),
      max_line_bytes_(max_line_bytes),
      file_(file),
      buffer_(kReadChunkBytes) {}

GzipLineStream::GzipLineStream(GzipLineStream&&) noexcept = default;
GzipLineStream& GzipLineStream::operator=(GzipLineStream&&) noexcept = default;
GzipLineStream::~GzipLineStream() = default;

Expected<GzipLineStream> GzipLineStream::Open(const std::string& path, const std::string& what,
                                              size_t max_line_bytes) {
  // O_NONBLOCK: opening a FIFO with no writer would otherwise block here, before any
  // stop could be seen. It is cleared once the file is known to be regular.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return MakeError(ErrorKind::kIo, "cannot open " + what + " '" + path + "': " + std::strerror(errno));
  struct stat st {};
  const bool stat_ok = ::fstat(fd, &st) == 0;
  if (!stat_ok || !S_ISREG(st.st_mode)) {
    const std::string why =
        !stat_ok ? std::strerror(errno) : std::string("not a regular file (") + FileKind(st.st_mode) + ")";
    ::close(fd);
    return MakeError(ErrorKind::kIo, "cannot open " + what + " '" + path + "': " + why);
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  errno = 0;
  gzFile file = gzdopen(fd, "rb");
  if (file == nullptr) {
    const int err = errno;
    ::close(fd);
    return MakeError(ErrorKind::kIo,
                     "cannot open " + what + " '" + path + "': " + (err != 0 ? std::strerror(err) : "out of memory"));
  }
  GzipLineStream stream(path, what, max_line_bytes, file);
  if (!stream.refill() && stream.read_error_) return MakeError(ErrorKind::kIo, stream.read_error_->message);
  return stream;
}

void GzipLineStream::endAfterBytes(int64_t bytes) {
  TESSERA_CHECK(bytes >= 0);
  end_after_bytes_ = bytes;
  // What was read ahead past the limit is dropped (lines already returned stay so).
  if (bytes_read_ > bytes) {
    const int64_t over = bytes_read_ - bytes;
    const int64_t unread = static_cast<int64_t>(buffer_end_ - buffer_pos_);
    buffer_end_ -= static_cast<size_t>(std::min(over, unread));
    bytes_read_ -= std::min(over, unread);
    input_done_ = true;
  }
}

bool GzipLineStream::refill() {
  if (input_done_) return false;
  size_t want = buffer_.size();
  if (end_after_bytes_ >= 0) {
    const int64_t left = end_after_bytes_ - bytes_read_;
    if (left <= 0) {
      input_done_ = true;
      buffer_pos_ = buffer_end_ = 0;
      return false;
    }
    want = static_cast<size_t>(std::min<int64_t>(left, static_cast<int64_t>(want)));
  }
  const int got = gzread(file_.get(), buffer_.data(), static_cast<unsigned>(want));
  if (got > 0) {
    buffer_pos_ = 0;
    buffer_end_ = static_cast<size_t>(got);
    bytes_read_ += got;
    return true;
  }
  input_done_ = true;
  buffer_pos_ = buffer_end_ = 0;
  int zerr = Z_OK;
  const char* zmsg = gzerror(file_.get(), &zerr);
  if (got < 0 || (zerr != Z_OK && zerr != Z_STREAM_END)) {
    const std::string why = zerr == Z_ERRNO ? std::strerror(errno) : (zmsg != nullptr ? zmsg : "unknown zlib error");
    read_error_ = MakeError(ErrorKind::kIo,
                            "reading " + what_ + " '" + path_ + "' after line " + std::to_string(line_number_) + ": " + why);
  }
  return false;
}

GzipLineStream::LineStatus GzipLineStream::readLine(std::stop_token stop) {
  line_.clear();
  bool too_long = false;
  bool any = false;
  for (;;) {
    if (stopped_ || stop.stop_requested()) {
      stopped_ = true;
      line_.clear();
      return LineStatus::kStopped;
    }
    if (buffer_pos_ == buffer_end_ && !refill()) {
      if (!any) return LineStatus::kEnd;
      break;  // last line without '\n'
    }
    any = true;
    const char* begin = buffer_.data() + buffer_pos_;
    const size_t avail = buffer_end_ - buffer_pos_;
    const void* nl = std::memchr(begin, '\n', avail);
    const size_t take = nl != nullptr ? static_cast<size_t>(static_cast<const char*>(nl) - begin) : avail;
    // Past the limit the rest of the line is dropped, so memory stays bounded.
    if (!too_long) {
      if (line_.size() + take > max_line_bytes_) {
        too_long = true;
        line_.clear();
      } else {
        line_.append(begin, take);
      }
    }
    buffer_pos_ += take;
    if (nl != nullptr) {
      ++buffer_pos_;
      break;
    }
  }
  ++line_number_;
  return too_long ? LineStatus::kTooLong : LineStatus::kLine;
}

}  // namespace tessera
