#pragma once
// Lines of a plain or gzipped text file (zlib reads both), read in chunks with a
// bound on the line length, so that a hostile file cannot make a line's memory grow
// without limit. CarmenLogReader reads its logs through it.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/Expected.h"

struct gzFile_s;  // zlib's handle; kept out of this header so users need not include zlib.h

namespace tessera {

class GzipLineStream {
 public:
  enum class LineStatus { kLine, kTooLong, kEnd };

  // Opens `path` and reads its first chunk now, so that unreadable inputs (a
  // directory, a broken gzip header) fail here rather than looking like an empty
  // file. `what` names the input in messages (e.g. "CARMEN log"). Errors: kIo, the
  // message naming the path.
  static Expected<GzipLineStream> Open(const std::string& path, const std::string& what, size_t max_line_bytes);

  // A moved-from stream may only be destroyed or assigned to.
  GzipLineStream(GzipLineStream&&) noexcept;
  GzipLineStream& operator=(GzipLineStream&&) noexcept;
  GzipLineStream(const GzipLineStream&) = delete;
  GzipLineStream& operator=(const GzipLineStream&) = delete;
  ~GzipLineStream();

  // The next line, without its '\n', in line(). A line longer than max_line_bytes is
  // kTooLong (line() is empty: the rest of it was dropped); the last line may lack
  // its '\n'. kEnd at the end of the input or when reading failed (readError()).
  LineStatus readLine();
  const std::string& line() const { return line_; }
  // 1-based number of the line readLine() returned last.
  int64_t lineNumber() const { return line_number_; }
  // Set when the input could not be read to its end (I/O error, truncated gzip).
  const std::optional<Error>& readError() const { return read_error_; }
  const std::string& path() const { return path_; }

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
  std::string line_;
  int64_t line_number_ = 0;
  std::optional<Error> read_error_;
};

}  // namespace tessera
