#include "db/route_repository.h"

#include <gtest/gtest.h>

#include "db/checksum.h"
#include "db/database.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

using testing::make_route;
using testing::TempDir;

template <typename F>
DbError catch_db(F&& f) {
  try {
    f();
  } catch (const DbError& e) {
    return e;
  }
  ADD_FAILURE() << "no DbError";
  return DbError(DbErrorCode::kIo, "none");
}

bool contains(const DbError& e, const std::string& s) {
  return std::string(e.what()).find(s) != std::string::npos;
}

TEST(RouteRepository, SaveLoadRoundTripKeepsEveryBitAndAbsentG) {
  TempDir dir("routes-rt");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const nav::RouteMap map = make_route(500, 3);
  const VersionInfo v = routes.save_by_name("campus", "the loop", map);
  EXPECT_EQ(v.version, 1);
  EXPECT_EQ(v.node_count, 500u);
  EXPECT_EQ(v.checksum, route_checksum(map));
  const StoredRoute back = routes.load_version(v.route_id, 1);
  EXPECT_TRUE(testing::same_nodes(back.map, map));
  EXPECT_EQ(back.info.checksum, v.checksum);
  EXPECT_EQ(routes.load_version_id(v.id).info.version, 1);
}

TEST(RouteRepository, TeachingAgainMakesANewVersion) {
  TempDir dir("routes-ver");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  routes.save_by_name("campus", "first", make_route(10, 1));
  const VersionInfo v2 = routes.save_by_name("campus", "ignored", make_route(20, 2));
  EXPECT_EQ(v2.version, 2);
  const auto list = routes.list_routes();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].description, "first");
  EXPECT_EQ(list[0].latest_version, 2);
  EXPECT_EQ(list[0].node_count, 20u);
  EXPECT_DOUBLE_EQ(list[0].length_m, 1.9);
  const auto versions = routes.list_versions(v2.route_id);
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_EQ(versions[0].node_count, 10u);
  EXPECT_EQ(routes.load_latest(v2.route_id).info.version, 2);
  EXPECT_EQ(routes.load_version(v2.route_id, 1).map.size(), 10u);
}

TEST(RouteRepository, NamesAreUniqueAndChecked) {
  TempDir dir("routes-names");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const auto a = routes.create_route("a", "");
  const auto b = routes.create_route("b", "");
  EXPECT_EQ(catch_db([&] { routes.create_route("a"); }).code(), DbErrorCode::kConflict);
  EXPECT_EQ(catch_db([&] { routes.update_route(b, "a", std::nullopt); }).code(),
            DbErrorCode::kConflict);
  EXPECT_EQ(catch_db([&] { routes.create_route(""); }).code(), DbErrorCode::kInvalidArgument);
  EXPECT_EQ(catch_db([&] { routes.create_route("x\ny"); }).code(), DbErrorCode::kInvalidArgument);
  routes.update_route(a, "c", std::string("new text"));
  EXPECT_EQ(routes.get_route(a).name, "c");
  EXPECT_EQ(routes.get_route(a).description, "new text");
  EXPECT_EQ(catch_db([&] { routes.get_route(999); }).code(), DbErrorCode::kNotFound);
  EXPECT_FALSE(routes.find_route("a"));
}

TEST(RouteRepository, InvalidRouteIsRefusedNamingTheNode) {
  TempDir dir("routes-invalid");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  std::vector<nav::RouteNode> nodes = make_route(10, 1).nodes();
  nodes[4].d_m = 0.1;
  const DbError e = catch_db([&] { routes.save_by_name("bad", "", nav::RouteMap(nodes)); });
  EXPECT_EQ(e.code(), DbErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(e, "node 4")) << e.what();
  EXPECT_TRUE(routes.list_routes().empty());  // the route row went with the failed transaction
}

TEST(RouteRepository, ChecksumMismatchOnLoadNamesTheVersion) {
  TempDir dir("routes-corrupt");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const VersionInfo v = routes.save_by_name("campus", "", make_route(50, 1));
  routes.save_by_name("campus", "", make_route(50, 2));
  {
    sql::Connection c(dir.file("m.db"), sql::Durability::kFull, 5.0, false);
    c.exec("UPDATE route_nodes SET bz_gauss = bz_gauss + 1e-9 WHERE version_id = " +
           std::to_string(v.id) + " AND idx = 17");
  }
  const DbError e = catch_db([&] { routes.load_version(v.route_id, 1); });
  EXPECT_EQ(e.code(), DbErrorCode::kCorrupt);
  EXPECT_TRUE(contains(e, "route 'campus' version 1")) << e.what();
  EXPECT_TRUE(contains(e, "checksum mismatch")) << e.what();
  EXPECT_NO_THROW(routes.load_version(v.route_id, 2));
  {
    sql::Connection c(dir.file("m.db"), sql::Durability::kFull, 5.0, false);
    c.exec("DELETE FROM route_nodes WHERE idx = 49");
  }
  EXPECT_EQ(catch_db([&] { routes.load_version(v.route_id, 2); }).code(), DbErrorCode::kCorrupt);
}

TEST(RouteRepository, DeletingARouteWithRunsNeedsForceAndRemovesThemTogether) {
  TempDir dir("routes-delete");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  auto runs = db.runs();
  const VersionInfo v = routes.save_by_name("campus", "", make_route(20, 1));
  const VersionInfo other = routes.save_by_name("other", "", make_route(20, 2));
  const auto run = runs.create_run({v.id, "dcs", "campus", 1});
  const auto kept = runs.create_run({other.id, "mnpc", "", std::nullopt});
  {
    auto writer = db.make_writer();
    Sample s;
    s.run_id = run;
    s.t_s = 0.0;
    writer->offer_sample(s);
    writer->record_event(Event{run, 0.0, Severity::kInfo, "start", "started", ""});
    writer->record_transition(Transition{run, 0, 0.0, 0.0, nav::kNoWinner, 3, "mnpc drives"});
  }
  const DbError e = catch_db([&] { routes.delete_route(v.route_id, false); });
  EXPECT_EQ(e.code(), DbErrorCode::kConflict);
  EXPECT_TRUE(contains(e, "1 run")) << e.what();
  EXPECT_EQ(runs.sample_count(run), 1);
  routes.delete_route(v.route_id, true);
  EXPECT_EQ(catch_db([&] { runs.get_run(run); }).code(), DbErrorCode::kNotFound);
  EXPECT_EQ(runs.sample_count(run), 0);
  EXPECT_TRUE(runs.transitions(run).empty());
  EXPECT_TRUE(runs.events(run).empty());
  EXPECT_EQ(runs.get_run(kept).method, "mnpc");
  EXPECT_EQ(routes.list_routes().size(), 1u);
  routes.delete_route(routes.create_route("free"), false);  // no runs: no force needed
  EXPECT_EQ(db.integrity_check(), "ok");
}

TEST(RouteRepository, ExportThenImportGivesTheSameChecksumInEveryFormat) {
  TempDir dir("routes-export");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const VersionInfo v = routes.save_by_name("campus", "a \"quoted\", description", make_route(300, 9));
  for (RouteFormat f : {RouteFormat::kJson, RouteFormat::kCsv, RouteFormat::kGeoJson}) {
    SCOPED_TRACE(std::string(to_string(f)));
    const std::string text = routes.export_version(v.route_id, 1, f);
    const VersionInfo copy = routes.import_version(text, f, "copy");
    EXPECT_EQ(copy.checksum, v.checksum);
    EXPECT_EQ(copy.source, "import");
    EXPECT_EQ(routes.get_route(copy.route_id).description, "a \"quoted\", description");
    const VersionInfo same_name = routes.import_version(text, f, "");
    EXPECT_EQ(same_name.route_id, v.route_id);  // the file's name: a new version of campus
  }
  EXPECT_EQ(routes.list_versions(v.route_id).size(), 4u);
}

TEST(RouteRepository, BadImportWritesNothing) {
  TempDir dir("routes-badimport");
  Database db(dir.file("m.db"));
  auto routes = db.routes();
  const VersionInfo v = routes.save_by_name("campus", "", make_route(30, 9));
  std::string text = routes.export_version(v.route_id, 1, RouteFormat::kCsv);
  text.resize(text.size() / 2);
  EXPECT_EQ(catch_db([&] { routes.import_version(text, RouteFormat::kCsv, "x"); }).code(),
            DbErrorCode::kInvalidArgument);
  EXPECT_EQ(routes.list_routes().size(), 1u);
  EXPECT_EQ(routes.list_versions(v.route_id).size(), 1u);
}

}  // namespace
}  // namespace magnav::db
