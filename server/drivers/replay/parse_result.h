#pragma once
// The replay parsers' one error style: a value, or a message that names the source and line.
// Parsers never throw and never crash on bad input.
#include <optional>
#include <string>
#include <utility>

namespace magnav::replay {

template <class T>
class ParseResult {
 public:
  static ParseResult ok(T value) {
    ParseResult r;
    r.value_ = std::move(value);
    return r;
  }
  static ParseResult fail(std::string error) {
    ParseResult r;
    r.error_ = std::move(error);
    return r;
  }
  explicit operator bool() const { return value_.has_value(); }
  const T& value() const { return *value_; }
  T& value() { return *value_; }
  const T* operator->() const { return &*value_; }
  // "SOURCE:LINE: what is wrong" (empty when ok).
  const std::string& error() const { return error_; }

 private:
  std::optional<T> value_;
  std::string error_;
};

}  // namespace magnav::replay
