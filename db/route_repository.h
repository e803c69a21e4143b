#pragma once
// Routes, their versions and nodes. Each RouteRepository owns its own SQLite connection
// (synchronous=FULL: a save returns only once the version is on disk) and is used by one thread
// at a time; make one per thread (they are cheap). Errors: DbError (db/error.h).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "db/options.h"
#include "db/route_file.h"
#include "db/sqlite.h"
#include "nav/route_map.h"

namespace magnav::db {

struct RouteInfo {
  std::int64_t id = 0;
  std::string name;
  std::string description;
  std::string created;          // ISO-8601 UTC, e.g. 2026-12-13T20:03:32.123Z
  int latest_version = 0;       // 0: no version yet
  double length_m = 0.0;        // of the latest version
  std::size_t node_count = 0;   // of the latest version
  std::string scenario = {};    // of the latest version: taught in it; empty = unknown
};

struct VersionInfo {
  std::int64_t id = 0;          // the version's own id (runs point to it)
  std::int64_t route_id = 0;
  std::string route_name;
  int version = 0;              // 1, 2, ... per route
  std::string created;
  double spacing_m = 0.0;
  std::size_t node_count = 0;
  double length_m = 0.0;
  std::string checksum;         // db/checksum.h
  std::string source;           // "teach" or "import"
  std::string scenario = {};    // the scenario it was taught in; empty = unknown (schema 7)
  std::size_t true_path_count = 0;  // poses of its stored true path (0: none)
};

// Where a version comes from besides its nodes (schema 7): the scenario it was taught in and
// the true path the robot drove while teaching (that scenario's world frame), when known.
struct Provenance {
  std::string scenario = {};               // empty: unknown
  std::vector<nav::Pose2> true_path = {};  // empty: unknown; else 2 .. kMaxTruePathPoses, finite
};

struct StoredRoute {
  VersionInfo info;
  nav::RouteMap map;
  std::vector<nav::Pose2> true_path = {};  // empty: none stored
};

enum class VersionSource { kTeach, kImport };

// What every store accepts (DbError kInvalidArgument naming what is wrong otherwise): a name of
// 1 to 200 bytes without control characters; a map that validates, of at most kMaxRouteNodes.
void check_route_name(std::string_view name);
void check_route_map(const nav::RouteMap& map);
// A scenario name of at most 200 bytes without control characters; a true path of 0 or 2 to
// kMaxTruePathPoses finite poses.
void check_provenance(const Provenance& provenance);

class RouteRepository {
 public:
  RouteRepository(const std::string& path, const DbOptions& options);

  // A new route without versions. kConflict when the name is taken, kInvalidArgument when the
  // name is empty, longer than 200 bytes or holds control characters.
  std::int64_t create_route(std::string_view name, std::string_view description = {});
  // Stores `map` as the route's next version (validated; kInvalidArgument names the node).
  VersionInfo save_version(std::int64_t route_id, const nav::RouteMap& map,
                           VersionSource source = VersionSource::kTeach,
                           const Provenance& provenance = {});
  // Teach and import: creates the route when the name is new, else adds a version. The
  // description is set only when the route is created. One transaction.
  VersionInfo save_by_name(std::string_view name, std::string_view description,
                           const nav::RouteMap& map, VersionSource source = VersionSource::kTeach,
                           const Provenance& provenance = {});

  std::vector<RouteInfo> list_routes();
  RouteInfo get_route(std::int64_t route_id);  // kNotFound
  std::optional<RouteInfo> find_route(std::string_view name);
  void update_route(std::int64_t route_id, const std::optional<std::string>& name,
                    const std::optional<std::string>& description);
  // Refused (kConflict, naming the run count) while runs point to a version, unless force:
  // then the runs (with their samples, transitions, events) and the route go in one
  // transaction.
  void delete_route(std::int64_t route_id, bool force);

  std::vector<VersionInfo> list_versions(std::int64_t route_id);
  VersionInfo get_version(std::int64_t route_id, int version);  // kNotFound
  // Loads and verifies the checksum (kCorrupt naming the route and version on mismatch).
  StoredRoute load_version(std::int64_t route_id, int version);
  StoredRoute load_version_id(std::int64_t version_id);
  StoredRoute load_latest(std::int64_t route_id);

  std::string export_version(std::int64_t route_id, int version, RouteFormat format);
  // The export carries the version's scenario and true path when stored (route_file.h).
  // Parses, validates and stores as a new version of the route named `name` (or the file's
  // name when `name` is empty), with the file's scenario and true path. Nothing is written
  // when the file is bad.
  VersionInfo import_version(std::string_view text, RouteFormat format, std::string_view name);

 private:
  std::int64_t insert_route(std::string_view name, std::string_view description);
  VersionInfo insert_version(std::int64_t route_id, const nav::RouteMap& map,
                             VersionSource source, const Provenance& provenance);
  void insert_true_path(std::int64_t version_id, const std::vector<nav::Pose2>& path);
  std::vector<nav::Pose2> load_true_path(std::int64_t version_id, std::size_t count);
  VersionInfo version_where(const std::string& where, std::int64_t a, std::int64_t b);
  StoredRoute load(const VersionInfo& info);

  sql::Connection conn_;
};

}  // namespace magnav::db
