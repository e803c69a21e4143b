// What the route file formats share, and the dispatch by format (route_file.h). The formats:
// route_file_json.cc (JSON, GeoJSON), route_file_csv.cc (CSV).
#include "db/route_file.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <set>
#include <vector>

#include "db/checksum.h"
#include "db/error.h"
#include "db/route_file_formats.h"
#include "nav/types.h"

namespace magnav::db {
namespace detail {

using nlohmann::json;
using nav::RouteNode;

[[noreturn]] void bad(const std::string& what) {
  throw DbError(DbErrorCode::kInvalidArgument, what);
}

std::string fmt(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

void check_import_size(std::string_view text) {
  if (text.size() > kMaxImportBytes) {
    bad("the file is " + std::to_string(text.size()) + " bytes, more than the limit of " +
        std::to_string(kMaxImportBytes) + " bytes (a route holds at most " +
        std::to_string(kMaxRouteNodes) + " nodes)");
  }
}

namespace {

// Checks what every format shares; where(i) names node i's place in the file.
void check_nodes(const std::vector<RouteNode>& nodes, double spacing_m,
                 const std::function<std::string(std::size_t)>& where) {
  if (!std::isfinite(spacing_m) || !(spacing_m > 0.0)) {
    bad("spacing_m must be a finite number > 0, is " + fmt(spacing_m));
  }
  if (nodes.empty()) bad("the route has 0 nodes (at least 2 needed)");
  if (nodes.size() < 2) bad("the route has 1 node (at least 2 needed)");
  if (nodes.size() > kMaxRouteNodes) {
    bad("the route has more than " + std::to_string(kMaxRouteNodes) + " nodes (the limit)");
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const RouteNode& n = nodes[i];
    const auto field = [&](const char* name) { return where(i) + ", " + name + ": "; };
    const std::pair<const char*, double> finite[] = {
        {"d_m", n.d_m},         {"theta_rad", n.theta_rad}, {"bz_gauss", n.bz_gauss},
        {"theta_y_rad", n.theta_y_rad}, {"x_m", n.x_m},     {"y_m", n.y_m}};
    for (const auto& [name, v] : finite) {
      if (!std::isfinite(v)) bad(field(name) + "not a finite number");
    }
    if (std::isinf(n.gl_m) || (std::isfinite(n.gl_m) && n.gl_m < 0.0)) {
      bad(field("gl_m") + "must be >= 0 or absent");
    }
    if (std::isinf(n.gr_m) || (std::isfinite(n.gr_m) && n.gr_m < 0.0)) {
      bad(field("gr_m") + "must be >= 0 or absent");
    }
    if (i > 0 && !(n.d_m > nodes[i - 1].d_m)) {
      bad(field("d_m") + fmt(n.d_m) + " is not greater than the previous node's " +
          fmt(nodes[i - 1].d_m) + " (d must increase)");
    }
    const double expected = static_cast<double>(i) * spacing_m;
    if (std::abs(n.d_m - expected) > 1e-6) {
      bad(field("d_m") + fmt(n.d_m) + ", expected " + fmt(expected) + " (node " +
          std::to_string(i) + " at spacing " + fmt(spacing_m) + " m from d = 0)");
    }
  }
}

}  // namespace

RouteDocument finish(std::string name, std::string description, std::vector<RouteNode> nodes,
                     double spacing_m, std::optional<std::string> checksum,
                     const std::function<std::string(std::size_t)>& where) {
  check_nodes(nodes, spacing_m, where);
  RouteDocument doc{std::move(name), std::move(description),
                    nav::RouteMap(std::move(nodes), spacing_m), std::nullopt};
  if (auto why = doc.map.validate()) bad("invalid route: " + *why);
  const std::string actual = route_checksum(doc.map);
  if (checksum && *checksum != actual) {
    bad("checksum: the file declares " + *checksum + " but its nodes give " + actual +
        " (truncated or edited file)");
  }
  doc.checksum = actual;
  return doc;
}

void check_index(std::int64_t index, std::size_t position, std::set<std::int64_t>& seen,
                 const std::string& where) {
  if (!seen.insert(index).second) bad(where + ", index: duplicate index " + std::to_string(index));
  if (index != static_cast<std::int64_t>(position)) {
    bad(where + ", index: " + std::to_string(index) + ", expected " + std::to_string(position) +
        " (indices must count 0, 1, 2, ... in order)");
  }
}

double number(const json& v, const std::string& where) {
  if (!v.is_number()) bad(where + ": expected a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(where + ": not a finite number");
  return d;
}

std::int64_t integer(const json& v, const std::string& where) {
  if (!v.is_number_integer()) bad(where + ": expected an integer, got " + v.dump().substr(0, 40));
  return v.get<std::int64_t>();
}

}  // namespace detail

std::string export_route(const RouteDocument& doc, RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return detail::export_json(doc);
    case RouteFormat::kCsv: return detail::export_csv(doc);
    case RouteFormat::kGeoJson: return detail::export_geojson(doc);
  }
  return {};
}

RouteDocument import_route(std::string_view text, RouteFormat format) {
  switch (format) {
    case RouteFormat::kJson: return detail::import_json(text);
    case RouteFormat::kCsv: return detail::import_csv(text);
    case RouteFormat::kGeoJson: return detail::import_geojson(text);
  }
  detail::bad("unknown format");
}

}  // namespace magnav::db
