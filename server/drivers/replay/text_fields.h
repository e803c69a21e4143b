#pragma once
// Small strict text helpers shared by the route-log and CARMEN parsers.
#include <optional>
#include <string_view>
#include <vector>

namespace magnav::replay::detail {

// Whole-token number: rejects trailing characters, empty text, "nan" and "inf".
std::optional<double> parse_finite_double(std::string_view text);
std::optional<long> parse_int(std::string_view text);
// Splits on runs of spaces/tabs (CARMEN).
std::vector<std::string_view> split_whitespace(std::string_view line);
// Splits on every comma (CSV without quoting); "a,,b" gives an empty middle field.
std::vector<std::string_view> split_commas(std::string_view line);
std::string_view trim(std::string_view text);
// Strips a trailing '\r' (files written on Windows).
std::string_view strip_cr(std::string_view line);
// Printable excerpt of a token for error messages (at most 24 characters).
std::string excerpt(std::string_view text);

}  // namespace magnav::replay::detail
