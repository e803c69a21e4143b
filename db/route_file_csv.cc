// The CSV route file (schema in db/README.md "Route files"): '# key: value' metadata lines, the
// header, one line per node.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "db/checksum.h"
#include "db/route_file_formats.h"
#include "db/route_file_meta.h"

namespace magnav::db::detail {

namespace {

using nlohmann::json;
using nav::RouteNode;

constexpr const char* kCsvHeader = "index,d_m,theta_rad,bz_gauss,theta_y_rad,gl_m,gr_m,x_m,y_m";
constexpr std::size_t kFields = 9;  // the index and the 8 columns of kColumns
constexpr const char* kColumns[] = {"d_m",  "theta_rad", "bz_gauss", "theta_y_rad",
                                    "gl_m", "gr_m",      "x_m",      "y_m"};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::string csv_string(const std::string& s) { return json(s).dump(); }

// One line's fields, trimmed; count is how many the line has (only the first kFields are kept).
struct Fields {
  std::array<std::string_view, kFields> at;
  std::size_t count = 0;
};

Fields split_fields(std::string_view line) {
  Fields f;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (f.count < kFields) f.at[f.count] = trim(line.substr(start, comma - start));
    ++f.count;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return f;
}

std::int64_t parse_index(std::string_view f, const std::string& at) {
  std::int64_t index = 0;
  auto r = std::from_chars(f.data(), f.data() + f.size(), index);
  if (r.ec != std::errc() || r.ptr != f.data() + f.size()) {
    bad(at + ", index: not an integer: '" + std::string(f) + "'");
  }
  return index;
}

// Column k of kColumns (field k + 1); gl_m and gr_m may be empty (absent: NaN).
double parse_column(std::string_view f, int k, const std::string& at) {
  const bool optional = k == 4 || k == 5;
  if (f.empty()) {
    if (!optional) bad(at + ", " + kColumns[k] + ": empty (only gl_m and gr_m may be)");
    return nav::kNaN;
  }
  double v = 0.0;
  auto r = std::from_chars(f.data(), f.data() + f.size(), v);
  if (r.ec != std::errc() || r.ptr != f.data() + f.size()) {
    bad(at + ", " + kColumns[k] + ": not a number: '" + std::string(f.substr(0, 40)) + "'");
  }
  if (!std::isfinite(v)) {
    bad(at + ", " + kColumns[k] + ": not a finite number: '" + std::string(f) + "'" +
        (optional ? " (leave the field empty for an absent value)" : ""));
  }
  return v;
}

// One CSV import: the metadata read so far, then the nodes with the line each came from.
class CsvImport {
 public:
  bool header_seen() const { return header_seen_; }

  // A '# key: value' line before the header; the value is JSON.
  void metadata(std::string_view line, const std::string& at) {
    const std::string_view body = trim(line.substr(1));
    const std::size_t colon = body.find(':');
    if (colon == std::string_view::npos) bad(at + ": expected '# key: value'");
    const std::string key(trim(body.substr(0, colon)));
    const std::string value(trim(body.substr(colon + 1)));
    auto as_json = [&]() {
      try {
        return json::parse(value);
      } catch (const json::exception&) {  // syntax, or a number past the double range
        bad(at + ", " + key + ": not a JSON value: " + value);
      }
    };
    const json v = as_json();
    if (key == "format") {
      if (v != kFormatName) bad(at + ", format: expected \"magnav-route\"");
      format_seen_ = true;
    } else if (key == "format_version") {
      if (v != kFormatVersion) bad(at + ", format_version: expected 1");
    } else if (key == "name" || key == "description" || key == "checksum") {
      if (!v.is_string()) bad(at + ", " + key + ": expected a quoted string");
      if (key == "name") name_ = v.get<std::string>();
      if (key == "description") description_ = v.get<std::string>();
      if (key == "checksum") checksum_ = v.get<std::string>();
    } else if (key == "spacing_m") {
      spacing_ = number(v, at + ", spacing_m");
    } else if (key == "node_count") {
      node_count_ = integer(v, at + ", node_count");
    } else if (!provenance_.read(key, v, at)) {
      bad(at + ", " + key + ": unknown key");
    }
  }

  void header(std::string_view line, const std::string& at) {
    if (line != kCsvHeader) {
      bad(at + ": expected the header '" + std::string(kCsvHeader) + "', got '" +
          std::string(line.substr(0, 100)) + "'");
    }
    if (!format_seen_) bad(at + ": missing '# format: \"magnav-route\"' before the header");
    header_seen_ = true;
  }

  void node(std::string_view line, const std::string& at, std::size_t line_no) {
    if (nodes_.size() >= kMaxRouteNodes) {
      bad(at + ": more than " + std::to_string(kMaxRouteNodes) + " nodes (the limit)");
    }
    const Fields fields = split_fields(line);
    if (fields.count != kFields) {
      bad(at + ": " + std::to_string(fields.count) + " fields, expected 9 (" + kCsvHeader + ")");
    }
    check_index(parse_index(fields.at[0], at), nodes_.size(), seen_, at);
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = parse_column(fields.at[static_cast<std::size_t>(k) + 1], k, at);
    nodes_.push_back(RouteNode{v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]});
    lines_.push_back(line_no);
  }

  // After the last line (line_no): the header was there and node_count agrees.
  RouteDocument finish_file(std::size_t line_no) {
    if (!header_seen_) bad("line " + std::to_string(line_no) + ": no header line (truncated file?)");
    if (node_count_ && *node_count_ != static_cast<std::int64_t>(nodes_.size())) {
      bad("node_count: the file declares " + std::to_string(*node_count_) + " nodes but holds " +
          std::to_string(nodes_.size()) + " (truncated file?)");
    }
    const std::vector<std::size_t>& lines = lines_;
    return provenance_.apply(finish(std::move(name_), std::move(description_), std::move(nodes_),
        spacing_, checksum_, [&lines](std::size_t i) { return "line " + std::to_string(lines[i]); }));
  }

 private:
  std::string name_, description_;
  double spacing_ = nav::RouteMap::kDefaultSpacingMeters;
  std::optional<std::string> checksum_;
  std::optional<std::int64_t> node_count_;
  bool header_seen_ = false, format_seen_ = false;
  CsvProvenance provenance_;
  std::vector<RouteNode> nodes_;
  std::vector<std::size_t> lines_;  // line number of each node
  std::set<std::int64_t> seen_;
};

}  // namespace

std::string export_csv(const RouteDocument& doc) {
  std::string out;
  out.reserve(doc.map.size() * 120 + 256);
  out += "# format: \"magnav-route\"\n# format_version: 1\n";
  out += "# name: " + csv_string(doc.name) + "\n";
  out += "# description: " + csv_string(doc.description) + "\n";
  out += "# spacing_m: " + fmt(doc.map.spacing_m()) + "\n";
  out += "# node_count: " + std::to_string(doc.map.size()) + "\n";
  out += "# checksum: \"" + route_checksum(doc.map) + "\"\n";
  out += csv_provenance(doc);
  out += kCsvHeader;
  out += '\n';
  const auto& ns = doc.map.nodes();
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const RouteNode& n = ns[i];
    out += std::to_string(i);
    for (double v : {n.d_m, n.theta_rad, n.bz_gauss, n.theta_y_rad, n.gl_m, n.gr_m, n.x_m, n.y_m}) {
      out += ',';
      if (!std::isnan(v)) out += fmt(v);
    }
    out += '\n';
  }
  return out;
}

RouteDocument import_csv(std::string_view text) {
  check_import_size(text);
  CsvImport file;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    const std::string at = "line " + std::to_string(line_no);
    if (line.empty()) {
      if (trim(text.substr(std::min(pos, text.size()))).find_first_not_of("\r\n") !=
          std::string_view::npos) {
        bad(at + ": empty line inside the file");
      }
      continue;
    }
    if (file.header_seen()) {
      file.node(line, at, line_no);
    } else if (line.front() == '#') {
      file.metadata(line, at);
    } else {
      file.header(line, at);
    }
  }
  return file.finish_file(line_no);
}

}  // namespace magnav::db::detail
