#pragma once
// Errors by kind. Environment failures and bad input are returned as an Error the
// caller must look at; broken invariants use TESSERA_CHECK (core/Check.h) and stop.
// Hand-written because GCC 12 has no std::expected and Debian 12 ships no
// tl-expected; this is the subset Tessera uses.
#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace tessera {

enum class ErrorKind {
  kInvalidArgument,  // an option or a request out of its domain
  kParse,            // malformed input text or bytes
  kInconsistent,     // sizes or fields that contradict each other
  kOutOfRange,       // a value outside what the geometry allows
  kIo,               // files, sockets
  kEnvironment,      // DDS entities, GL context, missing devices
};

const char* ToString(ErrorKind kind);

struct Error {
  ErrorKind kind;
  std::string message;
  std::string ToString() const;
};

inline Error MakeError(ErrorKind kind, std::string message) { return Error{kind, std::move(message)}; }

template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Expected(Error error) : v_(std::move(error)) {}  // NOLINT
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { assert(ok()); return std::get<0>(v_); }
  const T& value() const& { assert(ok()); return std::get<0>(v_); }
  T&& value() && { assert(ok()); return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { assert(!ok()); return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// Status: Expected with no value.
struct Ok {};
using Status = Expected<Ok>;
inline Status OkStatus() { return Ok{}; }

}  // namespace tessera
