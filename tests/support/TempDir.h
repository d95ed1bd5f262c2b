#pragma once
// A folder of its own for a test (mkdtemp under the system's temp folder), removed
// with everything in it when it goes out of scope.
#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>

namespace tessera {

class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "tessera-test") {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
    path_ = ::mkdtemp(pattern.data()) ? pattern : std::string();
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  std::string write(const std::string& name, std::string_view bytes) const {
    const std::string p = file(name);
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p;
  }
  // A sparse file of `bytes` bytes (no disk used): for the size limits.
  std::string sparse(const std::string& name, int64_t bytes) const {
    const std::string p = write(name, "");
    std::filesystem::resize_file(p, static_cast<uintmax_t>(bytes));
    return p;
  }

 private:
  std::string path_;
};

}  // namespace tessera
