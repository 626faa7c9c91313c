// Errors and results for fallible set-up (file reading, parsing, validation).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace chainshift {

// A user-facing failure: the message names the file, the element and the problem,
// e.g. "Fox.glb: accessor 12: count 30 runs past the end of bufferView 3".
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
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

}  // namespace chainshift
