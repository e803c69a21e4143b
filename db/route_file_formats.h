#pragma once
// Internal to the route files (route_file.h): what the three formats share (route_file.cc) and
// each format's reader and writer: JSON and GeoJSON in route_file_json.cc, CSV in
// route_file_csv.cc. Every failure is DbError(kInvalidArgument) naming the line or the field.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "nav/types.h"

namespace magnav::db::detail {

inline constexpr const char* kFormatName = "magnav-route";
inline constexpr int kFormatVersion = 1;

[[noreturn]] void bad(const std::string& what);
// The shortest text that reads back as the same double.
std::string fmt(double v);
// Refuses a file over kMaxImportBytes before anything is parsed.
void check_import_size(std::string_view text);
// The checks every format shares (spacing, node count and limit, finite fields, d from 0 at the
// spacing, RouteMap::validate, the declared checksum) and the document; where(i) names node i's
// place in the file.
RouteDocument finish(std::string name, std::string description, std::vector<nav::RouteNode> nodes,
                     double spacing_m, std::optional<std::string> checksum,
                     const std::function<std::string(std::size_t)>& where);
// Node `position`'s index: not seen before and equal to its position.
void check_index(std::int64_t index, std::size_t position, std::set<std::int64_t>& seen,
                 const std::string& where);
// A finite JSON number / a JSON integer; where names it in the error.
double number(const nlohmann::json& v, const std::string& where);
std::int64_t integer(const nlohmann::json& v, const std::string& where);

std::string export_json(const RouteDocument& doc);
RouteDocument import_json(std::string_view text);
std::string export_geojson(const RouteDocument& doc);
RouteDocument import_geojson(std::string_view text);
std::string export_csv(const RouteDocument& doc);
RouteDocument import_csv(std::string_view text);

}  // namespace magnav::db::detail
