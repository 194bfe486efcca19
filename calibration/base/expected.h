// Errors as values: Expected<T> holds a T or an Error (a code and a one-line message).
// Used across every module boundary; exceptions from OpenCV/Ceres are caught at the edge and
// turned into an Error. (std::expected is C++23; g++ 12 does not ship it.)
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace anthesis {

enum class ErrorCode {
  kInvalidArgument,  // bad options or input values (NaN, wrong sizes, out of range)
  kNotFound,         // a file, device or element that does not exist
  kIoError,          // a read or write that failed
  kParseError,       // malformed file or message
  kUnsupported,      // valid but not handled (e.g. an image type)
  kFailedPrecondition,  // wrong state for the request (e.g. not homed)
  kTimeout,          // a wait that ran out
  kCancelled,        // the caller asked to stop
  kUnreachable,      // a target the machine cannot reach
  kInternal,         // a bug or an unexpected library failure
};

const char* ErrorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;  // one line, says what was wrong and with what

  std::string ToString() const { return std::string(ErrorCodeName(code)) + ": " + message; }
};

inline Error MakeError(ErrorCode code, std::string message) { return Error{code, std::move(message)}; }

template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : data_(std::move(value)) {}  // NOLINT: implicit by design
  Expected(Error error) : data_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return data_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(data_); }
  const T& value() const& { return std::get<0>(data_); }
  T&& value() && { return std::get<0>(std::move(data_)); }
  const Error& error() const { return std::get<1>(data_); }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> data_;
};

// Status: success or an Error, for operations with no result value.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT: implicit by design
  static Status Ok() { return Status(); }

  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

}  // namespace anthesis

// Propagates an error from an expression returning Status or Expected<T>.
#define ANTHESIS_RETURN_IF_ERROR(expr)            \
  do {                                            \
    auto anthesis_status_ = (expr);               \
    if (!anthesis_status_.ok()) return anthesis_status_.error(); \
  } while (false)
