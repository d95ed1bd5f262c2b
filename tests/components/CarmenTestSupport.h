#pragma once
// Shared by the CARMEN tests (CarmenLineTest, CarmenLogReaderTest,
// CarmenLogReaderRealLogTest): line builders, temporary logs, read-all helpers.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "components/CarmenLogReader.h"

namespace tessera::carmen_test {

namespace fs = std::filesystem;

inline std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) {
    if (!out.empty()) out += ' ';
    out += p;
  }
  return out;
}

inline std::string Repeat(const std::string& token, int n) {
  std::vector<std::string> parts(static_cast<size_t>(n), token);
  return Join(parts);
}

// A FLASER line with `n` copies of `range` (or the given ranges) and pose/stamps.
inline std::string Flaser(const std::vector<std::string>& ranges, const std::string& stamp = "10.5",
                   const std::string& pose = "1 2 0.5") {
  return "FLASER " + std::to_string(ranges.size()) + " " + Join(ranges) + " " + pose + " " + pose + " " + stamp +
         " pippo " + stamp;
}
inline std::string FlaserN(int n, const std::string& range = "1.5", const std::string& stamp = "10.5") {
  return "FLASER " + std::to_string(n) + " " + Repeat(range, n) + " 1 2 0.5 1 2 0.5 " + stamp + " pippo " + stamp;
}

inline std::string RobotLaser(const std::string& ranges_with_count, const std::string& remissions_with_count,
                       const std::string& laser_pose, const std::string& robot_pose,
                       const std::string& max_range = "81.9", const std::string& stamp = "100.25") {
  return "ROBOTLASER1 0 -1.5707963 3.1415926 0.0174533 " + max_range + " 0.01 0 " + ranges_with_count + " " +
         remissions_with_count + " " + laser_pose + " " + robot_pose + " 0.1 0.2 0.3 0.4 0.5 " + stamp + " host " +
         stamp;
}

inline Expected<CarmenLine> Parse(const std::string& line, int64_t number = 17) {
  return ParseCarmenLine(line, CarmenParseContext{number});
}

// By value: the Expected is usually a temporary.
template <class T>
T As(const Expected<CarmenLine>& parsed) {
  EXPECT_TRUE(parsed.ok()) << (parsed.ok() ? "" : parsed.error().message);
  if (!parsed.ok()) return T{};
  const T* p = std::get_if<T>(&*parsed);
  EXPECT_NE(p, nullptr) << "wrong record type, index " << parsed->index();
  return p != nullptr ? *p : T{};
}

// Parse must fail, with the line number and every `needle` in the message.
inline void ExpectError(const std::string& line, ErrorKind kind, const std::vector<std::string>& needles) {
  const auto parsed = Parse(line, 17);
  ASSERT_FALSE(parsed.ok()) << "accepted: " << line.substr(0, 200);
  EXPECT_EQ(parsed.error().kind, kind) << parsed.error().message;
  EXPECT_EQ(parsed.error().message.rfind("line 17: ", 0), 0u) << parsed.error().message;
  for (const auto& n : needles)
    EXPECT_NE(parsed.error().message.find(n), std::string::npos) << "'" << n << "' not in: " << parsed.error().message;
}

enum class Compression { kPlain, kGzip };

class TempLog {
 public:
  TempLog(const std::string& text, Compression compression) {
    static int counter = 0;
    path_ =
        (fs::path(::testing::TempDir()) / ("carmen_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) +
                                           (compression == Compression::kGzip ? ".log.gz" : ".log")))
            .string();
    if (compression == Compression::kGzip) {
      gzFile f = gzopen(path_.c_str(), "wb");
      EXPECT_NE(f, nullptr);
      if (f != nullptr) {
        EXPECT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
        gzclose(f);
      }
    } else {
      std::ofstream(path_, std::ios::binary) << text;
    }
  }
  ~TempLog() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline CarmenLogReader OpenOrDie(const std::string& path, CarmenReaderOptions options = {}) {
  auto r = CarmenLogReader::Open(path, options);
  if (!r.ok()) ADD_FAILURE() << r.error().message;
  return std::move(r).value();
}

inline std::vector<CarmenScan> ReadAll(CarmenLogReader& reader) {
  std::vector<CarmenScan> out;
  while (auto s = reader.nextScan()) out.push_back(std::move(*s));
  return out;
}

inline std::vector<CarmenScan> ReadText(const std::string& text, CarmenReaderOptions options = {},
                                 CarmenStats* stats = nullptr, std::vector<CarmenLineError>* errors = nullptr) {
  TempLog log(text, Compression::kPlain);
  CarmenLogReader reader = OpenOrDie(log.path(), options);
  auto scans = ReadAll(reader);
  if (stats != nullptr) *stats = reader.stats();
  if (errors != nullptr) *errors = reader.errors();
  EXPECT_FALSE(reader.readError().has_value());
  return scans;
}

inline constexpr double kDeg = M_PI / 180.0;

}  // namespace tessera::carmen_test
