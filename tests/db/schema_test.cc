#include "db/schema.h"

#include <cmath>
#include <gtest/gtest.h>

#include "db/checksum.h"
#include "db/database.h"
#include "tests/db/test_util.h"

namespace magnav::db {
namespace {

using testing::TempDir;

sql::Connection raw(const std::string& path) {
  return sql::Connection(path, sql::Durability::kFull, 5.0, true);
}

// Writes, with plain SQL valid at `version`, a route with one version and (from version 2) a
// run with two samples: what an older program would have left in the file.
void fill_old_file(sql::Connection& c, int version) {
  if (version < 1) return;
  const nav::RouteMap map = testing::make_route(30, 7);
  c.exec("INSERT INTO routes(id, name, description) VALUES(1, 'old', 'from v" +
         std::to_string(version) + "')");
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
  if (version < 2) return;
  c.exec("INSERT INTO runs(id, route_version_id, method, scenario, seed) "
         "VALUES(5, 10, 'dcs', 'campus', 42);"
         "INSERT INTO run_samples(run_id, seq, t_s, d_m) VALUES(5, 0, 0.0, 0.0), (5, 1, 0.1, 0.05);"
         "INSERT INTO events(run_id, severity, code, text) VALUES(5, 'info', 'x', 'old event');");
}

TEST(Schema, FreshFileIsAtTheNewestVersionWithWalAndForeignKeys) {
  TempDir dir("schema-fresh");
  Database db(dir.file("m.db"));
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  auto c = raw(dir.file("m.db"));
  EXPECT_EQ(c.query_int("PRAGMA application_id"), kApplicationId);
  EXPECT_EQ(c.query_text("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(c.query_int("PRAGMA foreign_keys"), 1);
  EXPECT_EQ(c.query_int("PRAGMA synchronous"), 2);  // FULL
  EXPECT_EQ(db.integrity_check(), "ok");
}

TEST(Schema, MigratesFromEveryOlderVersionKeepingData) {
  for (int from = 0; from < kSchemaVersion; ++from) {
    SCOPED_TRACE("from version " + std::to_string(from));
    TempDir dir("schema-from");
    const std::string path = dir.file("m.db");
    {
      auto c = raw(path);
      ASSERT_EQ(migrate(c, from), from);
      EXPECT_EQ(schema_version(c), from);
      fill_old_file(c, from);
    }
    Database db(path);
    EXPECT_EQ(db.schema_version(), kSchemaVersion);
    EXPECT_EQ(db.integrity_check(), "ok");
    auto routes = db.routes();
    if (from >= 1) {
      const StoredRoute r = routes.load_version(1, 1);
      EXPECT_EQ(r.info.node_count, 30u);
      EXPECT_EQ(r.info.source, "teach");  // column added by migration 3, defaulted
      EXPECT_TRUE(testing::same_nodes(r.map, testing::make_route(30, 7)));
    } else {
      EXPECT_TRUE(routes.list_routes().empty());
    }
    auto runs = db.runs();
    if (from >= 2) {
      EXPECT_EQ(runs.get_run(5).seed, 42u);
      EXPECT_EQ(runs.sample_count(5), 2);
      EXPECT_EQ(runs.events(5).size(), 1u);
      const auto old_samples = runs.samples(5, 0, 10);
      ASSERT_EQ(old_samples.size(), 2u);
      EXPECT_TRUE(std::isnan(old_samples[0].true_along_m));  // column added by migration 4: NULL
    }
    // The migrated file takes new data of every kind.
    const VersionInfo v = routes.save_by_name("new", "", testing::make_route(5, 1));
    EXPECT_GT(runs.create_run({v.id, "dcs", "", std::nullopt}), 0);
  }
}

TEST(Schema, ReopeningDoesNotMigrateAgain) {
  TempDir dir("schema-reopen");
  { Database db(dir.file("m.db")); db.routes().create_route("a"); }
  Database db(dir.file("m.db"));
  EXPECT_EQ(db.routes().list_routes().size(), 1u);
}

TEST(Schema, NewerFileIsRefused) {
  TempDir dir("schema-newer");
  { Database db(dir.file("m.db")); }
  { auto c = raw(dir.file("m.db")); c.exec("PRAGMA user_version=99"); }
  try {
    Database db(dir.file("m.db"));
    FAIL() << "opened a newer file";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), DbErrorCode::kSchema);
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST(Schema, ForeignFileIsRefused) {
  TempDir dir("schema-foreign");
  { auto c = raw(dir.file("m.db")); c.exec("CREATE TABLE t(x)"); }
  try {
    Database db(dir.file("m.db"));
    FAIL() << "opened a foreign file";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), DbErrorCode::kSchema);
  }
  { auto c = raw(dir.file("b.db")); c.exec("PRAGMA user_version=1"); }
  EXPECT_THROW(Database(dir.file("b.db")), DbError);  // no application_id
}

TEST(Schema, FailingMigrationLeavesThePreviousVersion) {
  TempDir dir("schema-fail");
  auto c = raw(dir.file("m.db"));
  std::vector<Migration> list = {
      {1, "CREATE TABLE a(x);"},
      {2, "CREATE TABLE b(x); INSERT INTO a VALUES(1); CREATE TABLE a(y);"},  // fails at the end
  };
  EXPECT_THROW(migrate_with(c, list, 2), DbError);
  EXPECT_EQ(schema_version(c), 1);
  EXPECT_EQ(c.query_int("SELECT count(*) FROM sqlite_schema WHERE name = 'b'"), 0);
  EXPECT_EQ(c.query_int("SELECT count(*) FROM a"), 0);
}

}  // namespace
}  // namespace magnav::db
