#pragma once
// Lines of a plain or gzipped text file (zlib reads both), read in chunks with a
// bound on the line length, so that a hostile file cannot make a line's memory grow
// without limit, and with a stop token checked at every chunk, so that a huge line
// (a sparse file of zeros) cannot hold a shutdown back. Only regular files are read:
// a device or a pipe can be endless (/dev/zero) or block the open (a FIFO with no
// writer). CarmenLogReader reads its logs through it.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/Expected.h"

struct gzFile_s;  // zlib's handle; kept out of this header so users need not include zlib.h

namespace tessera {

class GzipLineStream {
 public:
  enum class LineStatus { kLine, kTooLong, kEnd, kStopped };

  // Opens `path` and reads its first chunk now, so that unreadable inputs (a
  // directory, a device, a FIFO, a broken gzip header) fail here rather than looking
  // like an empty file or blocking. The open does not block (O_NONBLOCK until the file
  // is known to be regular). `what` names the input in messages (e.g. "CARMEN log").
  // Errors: kIo, the message naming the path ("not a regular file" for anything else).
  static Expected<GzipLineStream> Open(const std::string& path, const std::string& what, size_t max_line_bytes);

  // A moved-from stream may only be destroyed or assigned to.
  GzipLineStream(GzipLineStream&&) noexcept;
  GzipLineStream& operator=(GzipLineStream&&) noexcept;
  GzipLineStream(const GzipLineStream&) = delete;
  GzipLineStream& operator=(const GzipLineStream&) = delete;
  ~GzipLineStream();

  // The next line, without its '\n', in line(). A line longer than max_line_bytes is
  // kTooLong (line() is empty: the rest of it was read up to its '\n' and dropped,
  // never kept); the last line may lack its '\n'. kEnd at the end of the input or
  // when reading failed (readError()). kStopped when `stop` was requested before the
  // line was complete (checked before every chunk, so within one chunk's read); the
  // stream is then mid-line and every later call returns kStopped.
  LineStatus readLine(std::stop_token stop = {});
  const std::string& line() const { return line_; }
  // 1-based number of the line readLine() returned last.
  int64_t lineNumber() const { return line_number_; }
  // Set when the input could not be read to its end (I/O error, truncated gzip).
  const std::optional<Error>& readError() const { return read_error_; }
  const std::string& path() const { return path_; }
  // Ends the input after `bytes` bytes of (uncompressed) text in all: readLine() then
  // returns kEnd as at the end of the file (a line cut by the limit is returned as the
  // last line, or kTooLong). For a look at a file's beginning that must stay bounded
  // when its first line is endless. Must be >= 0.
  void endAfterBytes(int64_t bytes);
  // Uncompressed bytes read from the file so far (whole chunks, read ahead of line()).
  int64_t bytesRead() const { return bytes_read_; }

 private:
  struct GzCloser {
    void operator()(gzFile_s* file) const;
  };
  GzipLineStream(std::string path, std::string what, size_t max_line_bytes, gzFile_s* file);
  bool refill();

  std::string path_;
  std::string what_;
  size_t max_line_bytes_ = 0;
  std::unique_ptr<gzFile_s, GzCloser> file_;
  std::vector<char> buffer_;
  size_t buffer_pos_ = 0;
  size_t buffer_end_ = 0;
  bool input_done_ = false;
  bool stopped_ = false;
  std::string line_;
  int64_t line_number_ = 0;
  int64_t bytes_read_ = 0;
  int64_t end_after_bytes_ = -1;  // -1: the whole file
  std::optional<Error> read_error_;
};

}  // namespace tessera
