#pragma once
// Import/export of one route version as JSON, CSV or GeoJSON (schemas in db/README.md).
// Export then import gives the same nodes bit for bit (doubles are written in their shortest
// round-trip form), hence the same checksum. Import is strict and all-or-nothing: a bad file
// throws DbError(kInvalidArgument) naming the line (CSV, JSON syntax) or the field
// ("nodes[12].bz_gauss") and nothing is returned, so nothing is written.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::db {

enum class RouteFormat { kJson, kCsv, kGeoJson };

// "json", "csv", "geojson"; DbError(kInvalidArgument) otherwise.
RouteFormat parse_route_format(std::string_view text);
std::string_view to_string(RouteFormat format);
std::string_view content_type(RouteFormat format);

// Limits of one route version: 100,000 nodes (10 km at 0.1 m), 64 MiB of file.
inline constexpr std::size_t kMaxRouteNodes = 100000;
inline constexpr std::size_t kMaxImportBytes = std::size_t{64} << 20;
// The true taught path of a version: at most 4 poses per node of the largest route.
inline constexpr std::size_t kMaxTruePathPoses = 4 * kMaxRouteNodes;

struct RouteDocument {
  std::string name;
  std::string description;
  nav::RouteMap map;
  // In a file: the checksum it declares (verified on import when present). On export: written.
  std::optional<std::string> checksum;
  // Where it was taught: the scenario's name (empty: unknown) and the true path the robot drove
  // while teaching, in that scenario's world frame (sim truth; empty: unknown). Neither is part
  // of the checksum (it covers the nodes).
  std::string scenario = {};
  std::vector<nav::Pose2> true_path = {};
};

std::string export_route(const RouteDocument& doc, RouteFormat format);

// Parses and validates (RouteMap::validate, node limit, declared checksum). Throws DbError.
RouteDocument import_route(std::string_view text, RouteFormat format);

}  // namespace magnav::db
