#pragma once
// Errors as values at I/O and parse boundaries (MCAP C++ style): a Result<T> holds a value or an
// Error, a code that says what kind of failure it is and a one-line message that says what
// failed and where. Callers branch on the code (a missing file, a corrupt take, a refused
// argument), and print the message.
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace ls {

/// What kind of failure an Error is. Stable: tests and callers branch on it.
enum class ErrorCode {
  kUnknown = 0,       ///< not classified (old call sites)
  kInvalidArgument,   ///< a caller's value is out of range or malformed
  kNotFound,          ///< a file, endpoint or name does not exist
  kIoError,           ///< reading or writing failed (permissions, disk full, short read)
  kCorrupt,           ///< the data is there but malformed (bad magic, CRC, truncated record)
  kUnsupported,       ///< a valid input this build or version does not handle
  kEmpty,             ///< the input holds nothing to work on (no frames, no messages)
  kAlreadyExists,     ///< refusing to overwrite
  kUnavailable,       ///< a peer or device is not there (no server, vanished camera)
  kNetwork,           ///< a socket failed
  kInternal,          ///< a broken invariant of this program
};

/// "invalid argument", "not found", ...: the code's name for logs and tests.
constexpr std::string_view errorCodeName(ErrorCode c) {
  switch (c) {
    case ErrorCode::kUnknown: return "error";
    case ErrorCode::kInvalidArgument: return "invalid argument";
    case ErrorCode::kNotFound: return "not found";
    case ErrorCode::kIoError: return "i/o error";
    case ErrorCode::kCorrupt: return "corrupt";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kEmpty: return "empty";
    case ErrorCode::kAlreadyExists: return "already exists";
    case ErrorCode::kUnavailable: return "unavailable";
    case ErrorCode::kNetwork: return "network";
    case ErrorCode::kInternal: return "internal";
  }
  return "error";
}

/// An error: one line, with context ("park.exr: cannot read file"), and its kind.
struct Error {
  std::string message;
  ErrorCode code = ErrorCode::kUnknown;
};

/// Shorthands: `return makeError(ErrorCode::kNotFound, path + ": no such file");`
inline Error makeError(ErrorCode code, std::string message) { return Error{std::move(message), code}; }

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}          // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}      // NOLINT(google-explicit-constructor)

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const std::string& error() const { return std::get<1>(v_).message; }
  /// kUnknown when ok() (no error).
  ErrorCode code() const { return ok() ? ErrorCode::kUnknown : std::get<1>(v_).code; }
  /// The whole error (code and message); only when !ok().
  const Error& status() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

/// Result<void>: success or an error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error)  // NOLINT(google-explicit-constructor)
      : error_(std::move(error.message)), code_(error.code), ok_(false) {}
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const std::string& error() const { return error_; }
  ErrorCode code() const { return code_; }

 private:
  std::string error_;
  ErrorCode code_ = ErrorCode::kUnknown;
  bool ok_ = true;
};

}  // namespace ls
