// Schema 7: where a route version was taught (scenario, true taught path) and the day of a run:
// migrated from version 6 without losing data, stored, loaded, and carried by every route file.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "db/checksum.h"
#include "db/database.h"
#include "db/error.h"
#include "db/route_file.h"
#include "db/schema.h"
#include "tests/db/import_error.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

using testing::import_error;
using testing::make_route;
using testing::TempDir;

constexpr RouteFormat kFormats[] = {RouteFormat::kJson, RouteFormat::kCsv, RouteFormat::kGeoJson};

// A wiggly path whose doubles have no short decimal form (a round trip must keep every bit).
std::vector<nav::Pose2> true_path(std::size_t n) {
  std::vector<nav::Pose2> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / 7.0;
    out.push_back({12.5 + t * 0.1 + 1e-9 * std::sin(t), -3.0 + std::cos(t) / 3.0, std::atan2(1.0, t + 1.0)});
  }
  return out;
}

bool same_path(const std::vector<nav::Pose2>& a, const std::vector<nav::Pose2>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].x_m != b[i].x_m || a[i].y_m != b[i].y_m || a[i].theta_rad != b[i].theta_rad) return false;
  }
  return true;
}

TEST(Provenance, MigrationFromVersion6KeepsRoutesAndRunsAndMarksThemUnknown) {
  TempDir dir("prov-migrate");
  const std::string path = dir.file("m.db");
  const nav::RouteMap map = make_route(20, 3);
  {
    sql::Connection c(path, sql::Durability::kFull, 5.0, true);
    ASSERT_EQ(migrate(c, 6), 6);
    c.exec("INSERT INTO routes(id, name) VALUES(1, 'old')");
    sql::Statement v(c,
                     "INSERT INTO route_versions(id, route_id, version, spacing_m, node_count, "
                     "length_m, checksum) VALUES(10, 1, 1, ?, ?, ?, ?)");
    v.bind(1, map.spacing_m()).bind(2, static_cast<std::int64_t>(map.size()));
    v.bind(3, map.length_m()).bind(4, route_checksum(map));
    v.run();
    sql::Statement n(c, "INSERT INTO route_nodes VALUES(10,?,?,?,?,?,?,?,?,?)");
    for (std::size_t i = 0; i < map.size(); ++i) {
      const auto& x = map[i];
      n.bind(1, static_cast<std::int64_t>(i)).bind(2, x.d_m).bind(3, x.theta_rad);
      n.bind(4, x.bz_gauss).bind(5, x.theta_y_rad).bind(6, x.gl_m).bind(7, x.gr_m);
      n.bind(8, x.x_m).bind(9, x.y_m);
      n.run();
      n.reset();
    }
    c.exec("INSERT INTO runs(id, route_version_id, method, scenario, seed) VALUES(5, 10, 'dcs', 'campus', 42)");
  }
  Database db(path);
  EXPECT_EQ(db.schema_version(), 7);
  EXPECT_EQ(db.integrity_check(), "ok");
  auto routes = db.routes();
  const StoredRoute old = routes.load_version(1, 1);
  EXPECT_TRUE(testing::same_nodes(old.map, map));
  EXPECT_EQ(old.info.scenario, "");  // unknown: taught before the scenario was recorded
  EXPECT_TRUE(old.true_path.empty());
  EXPECT_EQ(routes.get_route(1).scenario, "");
  auto runs = db.runs();
  EXPECT_EQ(runs.get_run(5).seed, 42u);
  EXPECT_EQ(runs.get_run(5).scenario, "campus");
  EXPECT_FALSE(runs.get_run(5).day.has_value());
  // The migrated file takes the new columns.
  const VersionInfo v2 =
      routes.save_by_name("old", "", make_route(20, 4), VersionSource::kTeach, {"small", true_path(9)});
  EXPECT_EQ(v2.version, 2);
  EXPECT_EQ(v2.scenario, "small");
  EXPECT_EQ(v2.true_path_count, 9u);
  EXPECT_EQ(routes.get_route(1).scenario, "small");  // of the latest version
  RunSpec spec{v2.id, "dcs", "small", 7u};
  spec.day = 3;
  const auto run = runs.create_run(spec);
  EXPECT_EQ(runs.get_run(run).day, 3);
}

TEST(Provenance, RepositoryStoresLoadsExportsAndImportsTheTruePathAndScenario) {
  TempDir dir("prov-repo");
  Database a(dir.file("a.db"));
  auto routes = a.routes();
  const auto path = true_path(57);
  const VersionInfo v =
      routes.save_by_name("campus", "d", make_route(40, 9), VersionSource::kTeach, {"campus", path});
  const StoredRoute back = routes.load_version(v.route_id, 1);
  EXPECT_TRUE(same_path(back.true_path, path));
  EXPECT_EQ(back.info.scenario, "campus");
  Database b(dir.file("b.db"));
  auto other = b.routes();
  for (RouteFormat f : kFormats) {
    SCOPED_TRACE(std::string(to_string(f)));
    const std::string file = routes.export_version(v.route_id, 1, f);
    const VersionInfo imported = other.import_version(file, f, "copy-" + std::string(to_string(f)));
    EXPECT_EQ(imported.source, "import");
    EXPECT_EQ(imported.scenario, "campus");
    const StoredRoute copy = other.load_version(imported.route_id, 1);
    EXPECT_TRUE(same_path(copy.true_path, path));
    EXPECT_EQ(copy.info.checksum, v.checksum);  // the checksum covers the nodes only
  }
  // A version without provenance exports none, and imports as unknown.
  const VersionInfo bare = routes.save_by_name("bare", "", make_route(5, 2));
  const std::string file = routes.export_version(bare.route_id, 1, RouteFormat::kJson);
  EXPECT_EQ(file.find("true_path"), std::string::npos);
  EXPECT_EQ(file.find("scenario"), std::string::npos);
  const VersionInfo again = other.import_version(file, RouteFormat::kJson, "bare");
  EXPECT_EQ(again.scenario, "");
  EXPECT_EQ(again.true_path_count, 0u);
}

TEST(Provenance, DeletingARouteDeletesItsTruePath) {
  TempDir dir("prov-delete");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const VersionInfo v = routes.save_by_name("r", "", make_route(5, 2), VersionSource::kTeach, {"s", true_path(4)});
  routes.delete_route(v.route_id, false);
  sql::Connection c(dir.file("m.db"), sql::Durability::kFull, 5.0, false);
  EXPECT_EQ(c.query_int("SELECT count(*) FROM route_true_path"), 0);
}

TEST(Provenance, BadProvenanceIsRefusedBeforeAnythingIsWritten) {
  TempDir dir("prov-bad");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  auto refused = [&](const Provenance& p, const std::string& words) {
    try {
      routes.save_by_name("x", "", make_route(5, 2), VersionSource::kTeach, p);
      ADD_FAILURE() << "accepted";
    } catch (const DbError& e) {
      EXPECT_EQ(e.code(), DbErrorCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused({"s", true_path(1)}, "true path has 1 poses");
  auto nan_path = true_path(3);
  nan_path[2].y_m = std::nan("");
  refused({"s", nan_path}, "pose 2 is not finite");
  refused({"bad\nname", {}}, "control character");
  EXPECT_TRUE(routes.list_routes().empty());
}

TEST(RouteFileProvenance, RoundTripOfEveryFormatKeepsScenarioAndTruePathBitExact) {
  for (RouteFormat f : kFormats) {
    SCOPED_TRACE(std::string(to_string(f)));
    RouteDocument doc{"campus", "", make_route(30, 5), std::nullopt, "campus-day", true_path(61)};
    const RouteDocument back = import_route(export_route(doc, f), f);
    EXPECT_EQ(back.scenario, "campus-day");
    EXPECT_TRUE(same_path(back.true_path, doc.true_path));
    EXPECT_TRUE(testing::same_nodes(back.map, doc.map));
    RouteDocument bare{"campus", "", make_route(30, 5), std::nullopt, "", {}};
    const RouteDocument bare_back = import_route(export_route(bare, f), f);
    EXPECT_EQ(bare_back.scenario, "");
    EXPECT_TRUE(bare_back.true_path.empty());
  }
}

TEST(RouteFileProvenance, MalformedProvenanceNamesTheField) {
  RouteDocument doc{"r", "", make_route(4, 1), std::nullopt, "s", true_path(3)};
  const std::string js = export_route(doc, RouteFormat::kJson);
  auto replaced = [](std::string text, const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? text : text.replace(at, from.size(), to);
  };
  EXPECT_NE(import_error(replaced(js, "\"scenario\": \"s\"", "\"scenario\": 3"), RouteFormat::kJson)
                .find("scenario: expected a string"),
            std::string::npos);
  // A pose of two values.
  nlohmann::json j = nlohmann::json::parse(js);
  j["true_path"][1] = {1.0, 2.0};
  EXPECT_NE(import_error(j.dump(), RouteFormat::kJson).find("true_path[1]: expected [x_m, y_m, theta_rad]"),
            std::string::npos);
  j["true_path"] = nlohmann::json::array({{1.0, 2.0, 3.0}});
  EXPECT_NE(import_error(j.dump(), RouteFormat::kJson).find("true_path: 1 pose"), std::string::npos);
  j["true_path"] = {{1.0, "a", 3.0}, {1.0, 2.0, 3.0}};
  EXPECT_NE(import_error(j.dump(), RouteFormat::kJson).find("true_path[0][1]: expected a number"),
            std::string::npos);
  // CSV: the line is named; a key given twice is refused.
  const std::string csv = export_route(doc, RouteFormat::kCsv);
  EXPECT_NE(import_error(replaced(csv, "# scenario: \"s\"", "# scenario: [1]"), RouteFormat::kCsv)
                .find("line 8, scenario: expected a string"),
            std::string::npos);
  EXPECT_NE(import_error(replaced(csv, "# scenario: \"s\"", "# scenario: \"s\"\n# scenario: \"t\""),
                         RouteFormat::kCsv)
                .find("scenario: given twice"),
            std::string::npos);
  // GeoJSON: the property path is named.
  nlohmann::json g = nlohmann::json::parse(export_route(doc, RouteFormat::kGeoJson));
  g["features"][0]["properties"]["true_path"] = "no";
  EXPECT_NE(import_error(g.dump(), RouteFormat::kGeoJson).find("features[0].properties.true_path: expected an array"),
            std::string::npos);
}

}  // namespace
}  // namespace magnav::db
