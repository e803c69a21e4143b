// What every route file format shares beside the nodes: format names and content types, and the
// provenance keys (route_file_meta.h).
#include "db/route_file_meta.h"

#include <cmath>

#include "db/error.h"

namespace magnav::db {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& what) {
  throw DbError(DbErrorCode::kInvalidArgument, what);
}

std::string read_scenario(const json& v, const std::string& where) {
  if (!v.is_string()) bad(where + ": expected a string, got " + std::string(v.type_name()));
  const std::string s = v.get<std::string>();
  if (s.size() > 200) bad(where + ": longer than 200 bytes");
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) bad(where + ": holds a control character");
  }
  return s;
}

std::vector<nav::Pose2> read_true_path(const json& v, const std::string& where) {
  if (!v.is_array()) bad(where + ": expected an array of [x_m, y_m, theta_rad]");
  if (v.size() > kMaxTruePathPoses) {
    bad(where + ": " + std::to_string(v.size()) + " poses, more than the limit of " +
        std::to_string(kMaxTruePathPoses));
  }
  if (v.size() == 1) bad(where + ": 1 pose (a path needs at least 2, or none)");
  std::vector<nav::Pose2> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    const json& p = v[i];
    if (!p.is_array() || p.size() != 3) bad(at + ": expected [x_m, y_m, theta_rad]");
    double xyz[3];
    for (std::size_t k = 0; k < 3; ++k) {
      if (!p[k].is_number()) bad(at + "[" + std::to_string(k) + "]: expected a number");
      xyz[k] = p[k].get<double>();
      if (!std::isfinite(xyz[k])) bad(at + "[" + std::to_string(k) + "]: not a finite number");
    }
    out.push_back({xyz[0], xyz[1], xyz[2]});
  }
  return out;
}

json true_path_json(const std::vector<nav::Pose2>& path) {
  json out = json::array();
  for (const auto& p : path) out.push_back(json::array({p.x_m, p.y_m, p.theta_rad}));
  return out;
}

}  // namespace

namespace detail {

void put_provenance(json& obj, const RouteDocument& doc) {
  if (!doc.scenario.empty()) obj["scenario"] = doc.scenario;
  if (!doc.true_path.empty()) obj["true_path"] = true_path_json(doc.true_path);
}

RouteDocument with_provenance(const json& obj, const std::string& path, RouteDocument doc) {
  if (auto it = obj.find("scenario"); it != obj.end() && !it->is_null())
    doc.scenario = read_scenario(*it, path + "scenario");
  if (auto it = obj.find("true_path"); it != obj.end() && !it->is_null())
    doc.true_path = read_true_path(*it, path + "true_path");
  return doc;
}

std::string csv_provenance(const RouteDocument& doc) {
  std::string out;
  if (!doc.scenario.empty()) out += "# scenario: " + json(doc.scenario).dump() + "\n";
  if (!doc.true_path.empty()) out += "# true_path: " + true_path_json(doc.true_path).dump() + "\n";
  return out;
}

bool CsvProvenance::read(const std::string& key, const json& value, const std::string& at) {
  if (key != "scenario" && key != "true_path") return false;
  if (obj_.contains(key)) bad(at + ", " + key + ": given twice");
  // Checked at once, so the error names this line.
  if (key == "scenario") (void)read_scenario(value, at + ", scenario");
  if (key == "true_path") (void)read_true_path(value, at + ", true_path");
  obj_[key] = value;
  return true;
}

RouteDocument CsvProvenance::apply(RouteDocument doc) const {
  return with_provenance(obj_, "", std::move(doc));
}

}  // namespace detail

RouteFormat parse_route_format(std::string_view text) {
  if (text == "json") return RouteFormat::kJson;
  if (text == "csv") return RouteFormat::kCsv;
  if (text == "geojson") return RouteFormat::kGeoJson;
  bad("format: expected json, csv or geojson, got '" + std::string(text.substr(0, 40)) + "'");
}

std::string_view to_string(RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return "json";
    case RouteFormat::kCsv: return "csv";
    case RouteFormat::kGeoJson: return "geojson";
  }
  return "json";
}

std::string_view content_type(RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return "application/json";
    case RouteFormat::kCsv: return "text/csv; charset=utf-8";
    case RouteFormat::kGeoJson: return "application/geo+json";
  }
  return "application/octet-stream";
}

}  // namespace magnav::db
