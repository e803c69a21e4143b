#pragma once
// Internal to the route files (route_file.cc): what every format holds beside the nodes, the
// provenance of a version (db/README.md "Route files"): "scenario", the name of the scenario it
// was taught in, and "true_path", the true taught path as [x_m, y_m, theta_rad] triples in that
// scenario's world frame. Both are optional: absent = unknown.
#include <string>

#include <nlohmann/json.hpp>

#include "db/route_file.h"

namespace magnav::db::detail {

// Adds "scenario" and "true_path" to `obj` when the document has them.
void put_provenance(nlohmann::json& obj, const RouteDocument& doc);
// Reads "scenario" and "true_path" of `obj` (path names it in errors) into doc; DbError
// (kInvalidArgument) naming the field when one is malformed.
RouteDocument with_provenance(const nlohmann::json& obj, const std::string& path,
                              RouteDocument doc);
// The CSV form: `# scenario: "..."` and `# true_path: [[x, y, theta], ...]` lines.
std::string csv_provenance(const RouteDocument& doc);

// Collects the provenance lines of a CSV file while its metadata is read.
class CsvProvenance {
 public:
  // False when `key` is not a provenance key; throws naming `at` when its value is malformed.
  bool read(const std::string& key, const nlohmann::json& value, const std::string& at);
  RouteDocument apply(RouteDocument doc) const;

 private:
  nlohmann::json obj_ = nlohmann::json::object();
};

}  // namespace magnav::db::detail
