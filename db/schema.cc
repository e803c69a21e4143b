#include "db/schema.h"

namespace magnav::db {

namespace {

constexpr const char* kNow = "(strftime('%Y-%m-%dT%H:%M:%fZ','now'))";

// Routes, their versions and nodes.
Migration routes_v1() {
  const std::string now = kNow;
  return {1, R"(
CREATE TABLE routes(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE CHECK(length(name) BETWEEN 1 AND 200),
  description TEXT NOT NULL DEFAULT '',
  created TEXT NOT NULL DEFAULT )" + now + R"();
CREATE TABLE route_versions(
  id INTEGER PRIMARY KEY,
  route_id INTEGER NOT NULL REFERENCES routes(id) ON DELETE CASCADE,
  version INTEGER NOT NULL CHECK(version >= 1),
  created TEXT NOT NULL DEFAULT )" + now + R"(,
  spacing_m REAL NOT NULL CHECK(spacing_m > 0),
  node_count INTEGER NOT NULL CHECK(node_count >= 2),
  length_m REAL NOT NULL,
  checksum TEXT NOT NULL,
  UNIQUE(route_id, version));
CREATE TABLE route_nodes(
  version_id INTEGER NOT NULL REFERENCES route_versions(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  d_m REAL NOT NULL,
  theta_rad REAL NOT NULL,
  bz_gauss REAL NOT NULL,
  theta_y_rad REAL NOT NULL,
  gl_m REAL,
  gr_m REAL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  PRIMARY KEY(version_id, idx)) WITHOUT ROWID;
)"};
}

// Runs, their samples, transitions and events.
Migration runs_v2() {
  const std::string now = kNow;
  return {2, R"(
CREATE TABLE runs(
  id INTEGER PRIMARY KEY,
  route_version_id INTEGER NOT NULL REFERENCES route_versions(id) ON DELETE RESTRICT,
  method TEXT NOT NULL,
  scenario TEXT,
  seed INTEGER,
  started TEXT NOT NULL DEFAULT )" + now + R"(,
  ended TEXT,
  outcome TEXT NOT NULL DEFAULT 'running'
    CHECK(outcome IN ('running','done','stopped','failed','estopped','interrupted')),
  stats TEXT NOT NULL DEFAULT '{}' CHECK(json_valid(stats)));
CREATE TABLE run_samples(
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  t_s REAL NOT NULL,
  d_m REAL, node_index INTEGER, x_m REAL, y_m REAL, theta_rad REAL,
  true_x_m REAL, true_y_m REAL, lateral_error_m REAL,
  winner TEXT,
  p_odometry REAL, p_geometric REAL, p_magnetic REAL, p_mnpc REAL,
  pm REAL, dgl_m REAL, dgr_m REAL,
  v_mps REAL, omega_radps REAL,
  stop TEXT, confidence REAL,
  PRIMARY KEY(run_id, seq)) WITHOUT ROWID;
CREATE TABLE run_transitions(
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  t_s REAL NOT NULL,
  d_m REAL,
  from_navigator TEXT,
  to_navigator TEXT,
  reason TEXT NOT NULL,
  PRIMARY KEY(run_id, seq)) WITHOUT ROWID;
CREATE TABLE events(
  id INTEGER PRIMARY KEY,
  run_id INTEGER REFERENCES runs(id) ON DELETE CASCADE,
  t_s REAL,
  created TEXT NOT NULL DEFAULT )" + now + R"(,
  severity TEXT NOT NULL CHECK(severity IN ('info','warning','error','critical')),
  code TEXT NOT NULL,
  text TEXT NOT NULL);
)"};
}

// Where a version came from; the indexes of runs and events.
Migration route_source_and_indexes_v3() {
  return {3, R"(
ALTER TABLE route_versions ADD COLUMN source TEXT NOT NULL DEFAULT 'teach'
  CHECK(source IN ('teach','import'));
CREATE INDEX runs_by_version ON runs(route_version_id);
CREATE INDEX events_by_run ON events(run_id);
)"};
}

// The true along-track position (simulator, or a replayed log with truth_along_m).
Migration true_along_v4() {
  return {4, R"(
ALTER TABLE run_samples ADD COLUMN true_along_m REAL;
)"};
}

// The e-stop latch: at most one row; present while the robot is e-stopped (db/safety_latch.h).
Migration safety_latch_v5() {
  const std::string now = kNow;
  return {5, R"(
CREATE TABLE safety_latch(
  id INTEGER PRIMARY KEY CHECK(id = 1),
  reason TEXT NOT NULL,
  since TEXT NOT NULL DEFAULT )" + now + R"();
)"};
}

// Everything else the dashboard shows of a cycle (db/README.md "Samples"): each navigator's
// alpha, eligibility, why-not, proposal and terms; the evidence; the filter; the obstacle box;
// the true heading. Rows written before stay readable: their new columns are NULL.
Migration sample_evidence_v6() {
  return {6, R"(
ALTER TABLE run_samples ADD COLUMN alpha_odometry REAL;
ALTER TABLE run_samples ADD COLUMN eligible_odometry INTEGER;
ALTER TABLE run_samples ADD COLUMN why_not_odometry TEXT;
ALTER TABLE run_samples ADD COLUMN why_not_value_odometry REAL;
ALTER TABLE run_samples ADD COLUMN why_not_threshold_odometry REAL;
ALTER TABLE run_samples ADD COLUMN omega_odometry_radps REAL;
ALTER TABLE run_samples ADD COLUMN offset_odometry_m REAL;
ALTER TABLE run_samples ADD COLUMN integral_odometry_rad REAL;
ALTER TABLE run_samples ADD COLUMN alpha_geometric REAL;
ALTER TABLE run_samples ADD COLUMN eligible_geometric INTEGER;
ALTER TABLE run_samples ADD COLUMN why_not_geometric TEXT;
ALTER TABLE run_samples ADD COLUMN why_not_value_geometric REAL;
ALTER TABLE run_samples ADD COLUMN why_not_threshold_geometric REAL;
ALTER TABLE run_samples ADD COLUMN omega_geometric_radps REAL;
ALTER TABLE run_samples ADD COLUMN offset_geometric_m REAL;
ALTER TABLE run_samples ADD COLUMN integral_geometric_rad REAL;
ALTER TABLE run_samples ADD COLUMN alpha_magnetic REAL;
ALTER TABLE run_samples ADD COLUMN eligible_magnetic INTEGER;
ALTER TABLE run_samples ADD COLUMN why_not_magnetic TEXT;
ALTER TABLE run_samples ADD COLUMN why_not_value_magnetic REAL;
ALTER TABLE run_samples ADD COLUMN why_not_threshold_magnetic REAL;
ALTER TABLE run_samples ADD COLUMN omega_magnetic_radps REAL;
ALTER TABLE run_samples ADD COLUMN offset_magnetic_m REAL;
ALTER TABLE run_samples ADD COLUMN integral_magnetic_rad REAL;
ALTER TABLE run_samples ADD COLUMN alpha_mnpc REAL;
ALTER TABLE run_samples ADD COLUMN eligible_mnpc INTEGER;
ALTER TABLE run_samples ADD COLUMN why_not_mnpc TEXT;
ALTER TABLE run_samples ADD COLUMN why_not_value_mnpc REAL;
ALTER TABLE run_samples ADD COLUMN why_not_threshold_mnpc REAL;
ALTER TABLE run_samples ADD COLUMN omega_mnpc_radps REAL;
ALTER TABLE run_samples ADD COLUMN offset_mnpc_m REAL;
ALTER TABLE run_samples ADD COLUMN integral_mnpc_rad REAL;
ALTER TABLE run_samples ADD COLUMN loc_theta_rad REAL;
ALTER TABLE run_samples ADD COLUMN d_sigma_m REAL;
ALTER TABLE run_samples ADD COLUMN odometry_d_m REAL;
ALTER TABLE run_samples ADD COLUMN bz_t_gauss REAL;
ALTER TABLE run_samples ADD COLUMN bz_n_gauss REAL;
ALTER TABLE run_samples ADD COLUMN gl_t_m REAL;
ALTER TABLE run_samples ADD COLUMN gl_n_m REAL;
ALTER TABLE run_samples ADD COLUMN gr_t_m REAL;
ALTER TABLE run_samples ADD COLUMN gr_n_m REAL;
ALTER TABLE run_samples ADD COLUMN gl_gain REAL;
ALTER TABLE run_samples ADD COLUMN gr_gain REAL;
ALTER TABLE run_samples ADD COLUMN lidar_reliable INTEGER;
ALTER TABLE run_samples ADD COLUMN magnetometer_reliable INTEGER;
ALTER TABLE run_samples ADD COLUMN odometry_age_s REAL;
ALTER TABLE run_samples ADD COLUMN magnetometer_age_s REAL;
ALTER TABLE run_samples ADD COLUMN lidar_age_s REAL;
ALTER TABLE run_samples ADD COLUMN obstacle INTEGER;
ALTER TABLE run_samples ADD COLUMN obstacle_distance_m REAL;
ALTER TABLE run_samples ADD COLUMN obstacle_points INTEGER;
ALTER TABLE run_samples ADD COLUMN true_theta_rad REAL;
)"};
}

// Where a route version was taught and where it really ran: the scenario (NULL: unknown, an
// import without one or a version stored before version 7), the true taught path in the
// scenario's world frame when it is known (route_true_path), and the day a run started with.
Migration provenance_v7() {
  return {7, R"(
ALTER TABLE route_versions ADD COLUMN scenario TEXT;
CREATE TABLE route_true_path(
  version_id INTEGER NOT NULL REFERENCES route_versions(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  theta_rad REAL NOT NULL,
  PRIMARY KEY(version_id, idx)) WITHOUT ROWID;
ALTER TABLE runs ADD COLUMN day INTEGER;
)"};
}

// The steps in order: one function each.
std::vector<Migration> build_migrations() {
  return {routes_v1(), runs_v2(), route_source_and_indexes_v3(), true_along_v4(),
          safety_latch_v5(), sample_evidence_v6(), provenance_v7()};
}

}  // namespace

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> list = build_migrations();
  return list;
}

int schema_version(sql::Connection& conn) {
  return static_cast<int>(conn.query_int("PRAGMA user_version"));
}

int migrate(sql::Connection& conn, int target) { return migrate_with(conn, migrations(), target); }

int migrate_with(sql::Connection& conn, const std::vector<Migration>& list, int target) {
  const int newest = list.empty() ? 0 : list.back().to_version;
  for (;;) {
    sql::Transaction tx(conn);  // re-read inside the write lock: two openers never both migrate
    const int version = schema_version(conn);
    const auto app_id = conn.query_int("PRAGMA application_id");
    if (version > newest) {
      throw DbError(DbErrorCode::kSchema,
                    conn.path() + ": schema version " + std::to_string(version) +
                        " is newer than this program's " + std::to_string(newest));
    }
    if (version == 0) {
      if (conn.query_int("SELECT count(*) FROM sqlite_schema") != 0) {
        throw DbError(DbErrorCode::kSchema, conn.path() + ": not a MagNav database (has tables, "
                                                          "user_version 0)");
      }
    } else if (app_id != kApplicationId) {
      throw DbError(DbErrorCode::kSchema,
                    conn.path() + ": not a MagNav database (application_id " +
                        std::to_string(app_id) + ")");
    }
    if (version >= target) return version;
    const Migration* next = nullptr;
    for (const Migration& m : list) {
      if (m.to_version == version + 1) next = &m;
    }
    if (!next) {
      throw DbError(DbErrorCode::kSchema,
                    conn.path() + ": no migration from version " + std::to_string(version));
    }
    try {
      conn.exec(next->sql);
      conn.exec("PRAGMA application_id=" + std::to_string(kApplicationId) +
                "; PRAGMA user_version=" + std::to_string(next->to_version));
    } catch (const DbError& e) {
      throw DbError(DbErrorCode::kSchema, "migration to version " +
                                              std::to_string(next->to_version) +
                                              " failed: " + e.what());
    }
    tx.commit();
  }
}

}  // namespace magnav::db
