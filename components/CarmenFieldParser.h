#pragma once
// The CARMEN line tokeniser and field parser that ParseCarmenLine's record parsers
// share (components/CarmenLine.cc). Every error it builds names its line and
// record ("line N: FLASER ..."), and it never allocates for counts that the line's
// own fields cannot back up.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "components/CarmenLine.h"
#include "core/Expected.h"
#include "core/Pose2.h"

namespace tessera::carmen {

bool IsSpace(char c);
// Splits on whitespace. The caller bounds the line length, so the vector is bounded too.
std::vector<std::string_view> Tokenize(std::string_view line);
// A token as it may appear in a message: fuzzed input can hold any byte and any length.
std::string Quote(std::string_view token);
bool IsRecordType(std::string_view token);
// The resolution rule documented on CarmenStamp, from the token's digits and exponent.
// Assumes `token` already parsed as a finite double.
int StampResolutionExp10(std::string_view token);

// Builds "line N: <what>" errors and parses fields, so every message names its line.
class CarmenFieldParser {
 public:
  CarmenFieldParser(int64_t line_number, std::string_view record) : line_(line_number), record_(record) {}

  Error error(ErrorKind kind, const std::string& what) const;
  // Any finite double; `name` says which field for the message.
  std::optional<Error> finite(std::string_view token, const std::string& name, double* out) const;
  std::optional<Error> integer(std::string_view token, const std::string& name, int64_t* out) const;
  std::optional<Error> range(std::string_view token, size_t index, double* out) const;
  std::optional<Error> pose(const std::vector<std::string_view>& t, size_t at, const std::string& name,
                            Pose2* out) const;
  // ipc_timestamp hostname logger_timestamp, starting at `at`.
  std::optional<Error> trailer(const std::vector<std::string_view>& t, size_t at, CarmenStamp* out) const;

  // "expects <expected>, got N fields".
  static std::string FieldCountMessage(size_t got, const std::string& expected);
  // Reads a declared count at t[at] and checks that the line has room for it plus
  // `after` more fields, so nothing is allocated for counts the line cannot back up.
  std::optional<Error> declaredCount(const std::vector<std::string_view>& t, size_t at, const std::string& what,
                                     int64_t min_count, size_t after, int64_t* count) const;
  std::optional<Error> noExtraFields(size_t got, size_t expected) const;
  std::optional<Error> ranges(const std::vector<std::string_view>& t, size_t at, int64_t count,
                              std::vector<double>* out) const;

 private:
  int64_t line_;
  std::string_view record_;
};

}  // namespace tessera::carmen
