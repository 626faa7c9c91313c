// Errors and results: every fallible public function returns a Result (or a Status) holding either
// its value or an Error with a message and a code; none throws.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace chainshift {

// What kind of failure an Error is, for a caller that reacts by kind (retry on another device, skip
// a file, report a bug) rather than by reading the message.
enum class ErrorCode {
  kInvalidInput,     // a file or value that cannot be used (the default): bad syntax, counts, references
  kLimit,            // input over a documented limit (io::LoadLimits, the GPU kernel's sizes)
  kInvalidArgument,  // a caller's argument: span sizes, indices, a plan that does not fit a clip
  kInvalidPlan,      // a RetargetPlan whose tables are inconsistent (validate())
  kIo,               // the file system: cannot open, read or write
  kVulkan,           // a Vulkan call failed; detail() is its VkResult
  kUnsupported,      // valid, but not available in this build or on this device
};

const char* error_code_name(ErrorCode code);

// A user-facing failure: the message names the file, the element and the problem,
// e.g. "Fox.glb: accessor 12: count 30 runs past the end of bufferView 3". code() says what kind;
// detail() carries a number that goes with it (the VkResult of a kVulkan error, 0 otherwise).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, ErrorCode code = ErrorCode::kInvalidInput, std::int64_t detail = 0)
      : std::runtime_error(message), code_(code), detail_(detail) {}
  ErrorCode code() const { return code_; }
  std::int64_t detail() const { return detail_; }

 private:
  ErrorCode code_;
  std::int64_t detail_;
};

// Either a value or an Error. Set-up functions return this; programming errors assert instead.
template <class T>
class Result {
 public:
  Result(T value) : state_(std::move(value)) {}         // NOLINT(google-explicit-constructor)
  Result(Error error) : state_(std::move(error)) {}     // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return ok(); }
  const T& value() const& { return checked(); }
  T& value() & { return checked(); }
  T&& value() && { return std::move(checked()); }
  const Error& error() const { return std::get<Error>(state_); }
  // The value, or throws the Error: for callers (CLI, tests) that prefer exceptions.
  T take() && {
    if (!ok()) throw std::get<Error>(state_);
    return std::move(std::get<T>(state_));
  }

 private:
  T& checked() {
    if (!ok()) throw std::get<Error>(state_);
    return std::get<T>(state_);
  }
  const T& checked() const {
    if (!ok()) throw std::get<Error>(state_);
    return std::get<T>(state_);
  }
  std::variant<T, Error> state_;
};

// The result of a fallible function that returns nothing.
using Status = Result<std::monostate>;
inline Status ok_status() { return Status(std::monostate{}); }

}  // namespace chainshift
