#pragma once
/// \file
/// Result<T>: the value of an operation that can fail on user data, or an Error that says
/// what was wrong and where (file, line or frame, value, constraint). See ../shared/STYLE.md.

#include <optional>
#include <type_traits>
#include <string>
#include <utility>
#include <variant>

namespace anatomirror {

/// A failure on user data: one line a user can act on.
struct Error {
  std::string message;  ///< e.g. "a.skeleton:12: joint count 24, expected 25"
};

/// Value-or-error. Never throws on access misuse in release builds: callers check ok().
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &std::get<T>(v_); }
  const T* operator->() const { return &std::get<T>(v_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const { return std::get<Error>(v_); }

 private:
  std::variant<T, Error> v_;
};

/// Result of an operation with no value.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)) {}  // NOLINT: implicit by design
  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return *error_; }

 private:
  std::optional<Error> error_;
};

/// Builds an Error from pieces: make_error("file.bvh:", 12, ": bad channel count").
template <typename... Parts>
Error make_error(const Parts&... parts) {
  std::string s;
  auto append = [&s](const auto& p) {
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(p)>>) {
      s += std::to_string(p);
    } else {
      s += p;
    }
  };
  (append(parts), ...);
  return Error{std::move(s)};
}

}  // namespace anatomirror
