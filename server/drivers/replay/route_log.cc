#include "server/drivers/replay/route_log.h"

#include <array>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include "server/drivers/replay/text_fields.h"

namespace magnav::replay {
namespace {

constexpr std::array<std::string_view, 8> kColumns = {
    "t_s", "odom_m", "heading_rad", "bz_gauss", "theta_y_rad", "gl_m", "gr_m", "truth_along_m"};

std::string where(std::string_view source, int line) {
  return std::string(source) + ":" + std::to_string(line) + ": ";
}

// One sample line into row (row.line set by the caller), checked against the rows before it;
// the error (naming the line) when it cannot be used.
std::optional<std::string> parse_row(std::string_view line, std::string_view source, int line_no,
                                     const std::vector<RouteLogRow>& before, RouteLogRow& row) {
  const auto fields = detail::split_commas(line);
  if (fields.size() != kColumns.size()) {
    return where(source, line_no) + "expected " + std::to_string(kColumns.size()) +
           " columns, got " + std::to_string(fields.size());
  }
  std::array<double, kColumns.size()> v{};
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    const std::string_view f = detail::trim(fields[c]);
    const bool optional = c >= 5;  // gl_m, gr_m, truth_along_m may be empty
    if (f.empty()) {
      if (!optional) {
        return where(source, line_no) + "column '" + std::string(kColumns[c]) + "' is empty";
      }
      v[c] = nav::kNaN;
      continue;
    }
    const auto number = detail::parse_finite_double(f);
    if (!number) {
      return where(source, line_no) + "column '" + std::string(kColumns[c]) +
             "': not a finite number: '" + detail::excerpt(f) + "'";
    }
    v[c] = *number;
  }
  row.t_s = v[0];
  row.odom_m = v[1];
  row.heading_rad = v[2];
  row.bz_gauss = v[3];
  row.theta_y_rad = v[4];
  row.gl_m = v[5];
  row.gr_m = v[6];
  row.truth_along_m = v[7];
  if (row.gl_m < 0.0 || row.gr_m < 0.0) return where(source, line_no) + "lateral distance is negative";
  if (before.empty()) return std::nullopt;
  const RouteLogRow& prev = before.back();
  if (!(row.t_s > prev.t_s)) {
    return where(source, line_no) + "time does not increase (t_s " + detail::excerpt(fields[0]) +
           " after line " + std::to_string(prev.line) + ")";
  }
  if (row.odom_m < prev.odom_m - kRouteLogTravelToleranceMeters) {
    return where(source, line_no) + "odom_m decreases (" + detail::excerpt(fields[1]) +
           " after line " + std::to_string(prev.line) + ")";
  }
  return std::nullopt;
}

}  // namespace

bool RouteLog::has_truth() const {
  for (const auto& r : rows) {
    if (!std::isnan(r.truth_along_m)) return true;
  }
  return false;
}

ParseResult<RouteLog> parse_route_log(std::istream& in, std::string_view source) {
  using Result = ParseResult<RouteLog>;
  RouteLog log;
  log.source = std::string(source);
  std::string raw;
  int line_no = 0;
  bool have_magic = false;
  bool have_header = false;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string_view line = detail::strip_cr(raw);
    if (detail::trim(line).empty()) continue;
    if (!have_magic) {
      if (line.substr(0, kRouteLogMagic.size()) != kRouteLogMagic) {
        return Result::fail(where(source, line_no) + "expected the comment line '" +
                            std::string(kRouteLogMagic) + "; ...', got '" +
                            detail::excerpt(line) + "'");
      }
      std::string_view rest = line.substr(2);
      log.comment = std::string(rest);
      have_magic = true;
      continue;
    }
    if (!have_header) {
      if (detail::trim(line) != kRouteLogHeader) {
        return Result::fail(where(source, line_no) + "expected the header '" +
                            std::string(kRouteLogHeader) + "', got '" + detail::excerpt(line) +
                            "'");
      }
      have_header = true;
      continue;
    }
    if (line.front() == '#') continue;  // later comments are allowed
    RouteLogRow row;
    row.line = line_no;
    if (auto err = parse_row(line, source, line_no, log.rows, row)) return Result::fail(*err);
    log.rows.push_back(row);
  }
  if (in.bad()) return Result::fail(std::string(source) + ": read error");
  if (!have_magic) return Result::fail(std::string(source) + ": empty file, not a route log");
  if (!have_header) return Result::fail(std::string(source) + ": no header line");
  if (log.rows.empty()) return Result::fail(std::string(source) + ": no samples");
  return Result::ok(std::move(log));
}

ParseResult<RouteLog> parse_route_log_text(std::string_view text, std::string_view source) {
  std::istringstream in{std::string(text)};
  return parse_route_log(in, source);
}

ParseResult<RouteLog> load_route_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) return ParseResult<RouteLog>::fail(path + ": cannot open");
  return parse_route_log(in, path);
}

}  // namespace magnav::replay
