#include "db/route_repository.h"

#include <cmath>
#include <memory>

#include "db/checksum.h"

namespace magnav::db {

void check_route_name(std::string_view name) {
  if (name.empty() || name.size() > 200) {
    throw DbError(DbErrorCode::kInvalidArgument,
                  "route name must be 1 to 200 bytes, is " + std::to_string(name.size()));
  }
  for (unsigned char c : name) {
    if (c < 0x20 || c == 0x7f) {
      throw DbError(DbErrorCode::kInvalidArgument, "route name holds a control character");
    }
  }
}

void check_route_map(const nav::RouteMap& map) {
  if (auto why = map.validate()) {
    throw DbError(DbErrorCode::kInvalidArgument, "invalid route: " + *why);
  }
  if (map.size() > kMaxRouteNodes) {
    throw DbError(DbErrorCode::kInvalidArgument,
                  "route has " + std::to_string(map.size()) + " nodes, more than the limit of " +
                      std::to_string(kMaxRouteNodes));
  }
}

void check_provenance(const Provenance& provenance) {
  if (provenance.scenario.size() > 200) {
    throw DbError(DbErrorCode::kInvalidArgument, "scenario name longer than 200 bytes");
  }
  for (unsigned char c : provenance.scenario) {
    if (c < 0x20 || c == 0x7f) {
      throw DbError(DbErrorCode::kInvalidArgument, "scenario name holds a control character");
    }
  }
  const auto& path = provenance.true_path;
  if (path.size() == 1 || path.size() > kMaxTruePathPoses) {
    throw DbError(DbErrorCode::kInvalidArgument,
                  "true path has " + std::to_string(path.size()) + " poses (0, or 2 to " +
                      std::to_string(kMaxTruePathPoses) + ")");
  }
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (!std::isfinite(path[i].x_m) || !std::isfinite(path[i].y_m) ||
        !std::isfinite(path[i].theta_rad)) {
      throw DbError(DbErrorCode::kInvalidArgument,
                    "true path pose " + std::to_string(i) + " is not finite");
    }
  }
}

namespace {

void check_name(std::string_view name) { check_route_name(name); }

std::string_view source_text(VersionSource s) {
  return s == VersionSource::kImport ? "import" : "teach";
}

constexpr const char* kVersionColumns =
    "SELECT v.id, v.route_id, r.name, v.version, v.created, v.spacing_m, v.node_count, "
    "v.length_m, v.checksum, v.source, coalesce(v.scenario, ''), "
    "(SELECT count(*) FROM route_true_path p WHERE p.version_id = v.id) "
    "FROM route_versions v JOIN routes r ON r.id = v.route_id ";

VersionInfo read_version(const sql::Statement& s) {
  VersionInfo v;
  v.id = s.column_int(0);
  v.route_id = s.column_int(1);
  v.route_name = s.column_text(2);
  v.version = static_cast<int>(s.column_int(3));
  v.created = s.column_text(4);
  v.spacing_m = s.column_double(5);
  v.node_count = static_cast<std::size_t>(s.column_int(6));
  v.length_m = s.column_double(7);
  v.checksum = s.column_text(8);
  v.source = s.column_text(9);
  v.scenario = s.column_text(10);
  v.true_path_count = static_cast<std::size_t>(s.column_int(11));
  return v;
}

constexpr const char* kRouteColumns =
    "SELECT r.id, r.name, r.description, r.created, "
    "coalesce(v.version, 0), coalesce(v.length_m, 0), coalesce(v.node_count, 0), "
    "coalesce(v.scenario, '') FROM routes r "
    "LEFT JOIN route_versions v ON v.route_id = r.id AND v.version = "
    "(SELECT max(version) FROM route_versions WHERE route_id = r.id) ";

RouteInfo read_route(const sql::Statement& s) {
  RouteInfo r;
  r.id = s.column_int(0);
  r.name = s.column_text(1);
  r.description = s.column_text(2);
  r.created = s.column_text(3);
  r.latest_version = static_cast<int>(s.column_int(4));
  r.length_m = s.column_double(5);
  r.node_count = static_cast<std::size_t>(s.column_int(6));
  r.scenario = s.column_text(7);
  return r;
}

}  // namespace

RouteRepository::RouteRepository(const std::string& path, const DbOptions& options)
    : conn_(path, sql::Durability::kFull, options.busy_timeout_seconds, /*create=*/false) {}

std::int64_t RouteRepository::insert_route(std::string_view name, std::string_view description) {
  check_name(name);
  sql::Statement find(conn_, "SELECT 1 FROM routes WHERE name = ?");
  find.bind(1, name);
  if (find.step()) {
    throw DbError(DbErrorCode::kConflict, "route name '" + std::string(name) + "' is taken");
  }
  sql::Statement s(conn_, "INSERT INTO routes(name, description) VALUES(?, ?)");
  s.bind(1, name).bind(2, description);
  s.run();
  return conn_.last_insert_rowid();
}

std::int64_t RouteRepository::create_route(std::string_view name, std::string_view description) {
  sql::Transaction tx(conn_);
  const std::int64_t id = insert_route(name, description);
  tx.commit();
  return id;
}

VersionInfo RouteRepository::insert_version(std::int64_t route_id, const nav::RouteMap& map,
                                            VersionSource source, const Provenance& provenance) {
  check_route_map(map);
  check_provenance(provenance);
  sql::Statement next(conn_,
                      "SELECT coalesce(max(version), 0) + 1 FROM route_versions WHERE route_id = ?");
  next.bind(1, route_id);
  next.step();
  const std::int64_t version = next.column_int(0);
  {
    sql::Statement exists(conn_, "SELECT 1 FROM routes WHERE id = ?");
    exists.bind(1, route_id);
    if (!exists.step()) {
      throw DbError(DbErrorCode::kNotFound, "no route with id " + std::to_string(route_id));
    }
  }
  const std::string checksum = route_checksum(map);
  sql::Statement ins(conn_,
                     "INSERT INTO route_versions(route_id, version, spacing_m, node_count, "
                     "length_m, checksum, source, scenario) VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  ins.bind(1, route_id)
      .bind(2, version)
      .bind(3, map.spacing_m())
      .bind(4, static_cast<std::int64_t>(map.size()))
      .bind(5, map.length_m())
      .bind(6, checksum)
      .bind(7, source_text(source));
  if (provenance.scenario.empty()) {
    ins.bind_null(8);
  } else {
    ins.bind(8, provenance.scenario);
  }
  ins.run();
  const std::int64_t version_id = conn_.last_insert_rowid();
  // Multi-row INSERTs: one statement step per kRowsPerInsert nodes is faster than one per node
  // (10,000 nodes: see the benchmark in tests/db/db_bench.cc).
  constexpr std::size_t kRowsPerInsert = 64;
  auto insert_sql = [](std::size_t rows) {
    std::string q =
        "INSERT INTO route_nodes(version_id, idx, d_m, theta_rad, bz_gauss, theta_y_rad, gl_m, "
        "gr_m, x_m, y_m) VALUES";
    for (std::size_t r = 0; r < rows; ++r) q += r ? ",(?,?,?,?,?,?,?,?,?,?)" : "(?,?,?,?,?,?,?,?,?,?)";
    return q;
  };
  const auto& ns = map.nodes();
  std::unique_ptr<sql::Statement> many;
  std::unique_ptr<sql::Statement> one;
  std::size_t i = 0;
  while (i < ns.size()) {
    const bool full = ns.size() - i >= kRowsPerInsert;
    sql::Statement* st = nullptr;
    if (full) {
      if (!many) many = std::make_unique<sql::Statement>(conn_, insert_sql(kRowsPerInsert));
      st = many.get();
    } else {
      if (!one) one = std::make_unique<sql::Statement>(conn_, insert_sql(1));
      st = one.get();
    }
    const std::size_t rows = full ? kRowsPerInsert : 1;
    for (std::size_t r = 0; r < rows; ++r, ++i) {
      const nav::RouteNode& n = ns[i];
      const int b = static_cast<int>(r) * 10;
      st->bind(b + 1, version_id)
          .bind(b + 2, static_cast<std::int64_t>(i))
          .bind(b + 3, n.d_m)
          .bind(b + 4, n.theta_rad)
          .bind(b + 5, n.bz_gauss)
          .bind(b + 6, n.theta_y_rad)
          .bind(b + 7, n.gl_m)  // NaN binds NULL: absent
          .bind(b + 8, n.gr_m)
          .bind(b + 9, n.x_m)
          .bind(b + 10, n.y_m);
    }
    st->run();
    st->reset();
  }
  insert_true_path(version_id, provenance.true_path);
  return version_where("WHERE v.id = ?", version_id, 0);
}

void RouteRepository::insert_true_path(std::int64_t version_id,
                                       const std::vector<nav::Pose2>& path) {
  sql::Statement ins(conn_,
                     "INSERT INTO route_true_path(version_id, idx, x_m, y_m, theta_rad) "
                     "VALUES(?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < path.size(); ++i) {
    ins.bind(1, version_id)
        .bind(2, static_cast<std::int64_t>(i))
        .bind(3, path[i].x_m)
        .bind(4, path[i].y_m)
        .bind(5, path[i].theta_rad);
    ins.run();
    ins.reset();
  }
}

std::vector<nav::Pose2> RouteRepository::load_true_path(std::int64_t version_id,
                                                        std::size_t count) {
  std::vector<nav::Pose2> out;
  if (count == 0) return out;
  out.reserve(count);
  sql::Statement s(conn_,
                   "SELECT x_m, y_m, theta_rad FROM route_true_path WHERE version_id = ? "
                   "ORDER BY idx");
  s.bind(1, version_id);
  while (s.step()) out.push_back({s.column_real(0), s.column_real(1), s.column_real(2)});
  return out;
}

VersionInfo RouteRepository::save_version(std::int64_t route_id, const nav::RouteMap& map,
                                          VersionSource source, const Provenance& provenance) {
  sql::Transaction tx(conn_);
  VersionInfo info = insert_version(route_id, map, source, provenance);
  tx.commit();
  return info;
}

VersionInfo RouteRepository::save_by_name(std::string_view name, std::string_view description,
                                          const nav::RouteMap& map, VersionSource source,
                                          const Provenance& provenance) {
  check_name(name);
  sql::Transaction tx(conn_);
  std::int64_t route_id = 0;
  {
    sql::Statement find(conn_, "SELECT id FROM routes WHERE name = ?");
    find.bind(1, name);
    route_id = find.step() ? find.column_int(0) : insert_route(name, description);
  }
  VersionInfo info = insert_version(route_id, map, source, provenance);
  tx.commit();
  return info;
}

std::vector<RouteInfo> RouteRepository::list_routes() {
  sql::Statement s(conn_, std::string(kRouteColumns) + "ORDER BY r.id");
  std::vector<RouteInfo> out;
  while (s.step()) out.push_back(read_route(s));
  return out;
}

RouteInfo RouteRepository::get_route(std::int64_t route_id) {
  sql::Statement s(conn_, std::string(kRouteColumns) + "WHERE r.id = ?");
  s.bind(1, route_id);
  if (!s.step()) {
    throw DbError(DbErrorCode::kNotFound, "no route with id " + std::to_string(route_id));
  }
  return read_route(s);
}

std::optional<RouteInfo> RouteRepository::find_route(std::string_view name) {
  sql::Statement s(conn_, std::string(kRouteColumns) + "WHERE r.name = ?");
  s.bind(1, name);
  if (!s.step()) return std::nullopt;
  return read_route(s);
}

void RouteRepository::update_route(std::int64_t route_id, const std::optional<std::string>& name,
                                   const std::optional<std::string>& description) {
  if (name) check_name(*name);
  sql::Transaction tx(conn_);
  get_route(route_id);
  if (name) {
    sql::Statement find(conn_, "SELECT 1 FROM routes WHERE name = ? AND id != ?");
    find.bind(1, *name).bind(2, route_id);
    if (find.step()) throw DbError(DbErrorCode::kConflict, "route name '" + *name + "' is taken");
    sql::Statement s(conn_, "UPDATE routes SET name = ? WHERE id = ?");
    s.bind(1, *name).bind(2, route_id);
    s.run();
  }
  if (description) {
    sql::Statement s(conn_, "UPDATE routes SET description = ? WHERE id = ?");
    s.bind(1, *description).bind(2, route_id);
    s.run();
  }
  tx.commit();
}

void RouteRepository::delete_route(std::int64_t route_id, bool force) {
  sql::Transaction tx(conn_);
  const RouteInfo route = get_route(route_id);
  sql::Statement count(conn_,
                       "SELECT count(*) FROM runs WHERE route_version_id IN "
                       "(SELECT id FROM route_versions WHERE route_id = ?)");
  count.bind(1, route_id);
  count.step();
  const std::int64_t runs = count.column_int(0);
  if (runs > 0 && !force) {
    throw DbError(DbErrorCode::kConflict,
                  "route '" + route.name + "' is used by " + std::to_string(runs) +
                      " run(s); delete with force to remove them too");
  }
  if (runs > 0) {
    sql::Statement del(conn_,
                       "DELETE FROM runs WHERE route_version_id IN "
                       "(SELECT id FROM route_versions WHERE route_id = ?)");
    del.bind(1, route_id);
    del.run();
  }
  sql::Statement del(conn_, "DELETE FROM routes WHERE id = ?");
  del.bind(1, route_id);
  del.run();
  tx.commit();
}

std::vector<VersionInfo> RouteRepository::list_versions(std::int64_t route_id) {
  get_route(route_id);
  sql::Statement s(conn_, std::string(kVersionColumns) + "WHERE v.route_id = ? ORDER BY v.version");
  s.bind(1, route_id);
  std::vector<VersionInfo> out;
  while (s.step()) out.push_back(read_version(s));
  return out;
}

VersionInfo RouteRepository::version_where(const std::string& where, std::int64_t a,
                                           std::int64_t b) {
  sql::Statement s(conn_, std::string(kVersionColumns) + where);
  s.bind(1, a);
  if (where.find("?", where.find('?') + 1) != std::string::npos) s.bind(2, b);
  if (!s.step()) {
    throw DbError(DbErrorCode::kNotFound,
                  where.find("route_id") != std::string::npos
                      ? "route " + std::to_string(a) + " has no version " + std::to_string(b)
                      : "no route version with id " + std::to_string(a));
  }
  return read_version(s);
}

VersionInfo RouteRepository::get_version(std::int64_t route_id, int version) {
  return version_where("WHERE v.route_id = ? AND v.version = ?", route_id, version);
}

StoredRoute RouteRepository::load(const VersionInfo& info) {
  const std::string name = "route '" + info.route_name + "' version " +
                           std::to_string(info.version) + " (version id " +
                           std::to_string(info.id) + ")";
  sql::Statement s(conn_,
                   "SELECT idx, d_m, theta_rad, bz_gauss, theta_y_rad, gl_m, gr_m, x_m, y_m "
                   "FROM route_nodes WHERE version_id = ? ORDER BY idx");
  s.bind(1, info.id);
  std::vector<nav::RouteNode> nodes;
  nodes.reserve(info.node_count);
  while (s.step()) {
    if (s.column_int(0) != static_cast<std::int64_t>(nodes.size())) {
      throw DbError(DbErrorCode::kCorrupt, name + ": node index " +
                                               std::to_string(s.column_int(0)) + " missing or "
                                               "out of order (expected " +
                                               std::to_string(nodes.size()) + ")");
    }
    nodes.push_back(nav::RouteNode{s.column_real(1), s.column_real(2), s.column_real(3),
                                   s.column_real(4), s.column_double(5), s.column_double(6),
                                   s.column_real(7), s.column_real(8)});  // gl/gr: NULL = NaN
  }
  if (nodes.size() != info.node_count) {
    throw DbError(DbErrorCode::kCorrupt, name + ": " + std::to_string(nodes.size()) +
                                             " nodes stored, " +
                                             std::to_string(info.node_count) + " expected");
  }
  StoredRoute out{info, nav::RouteMap(std::move(nodes), info.spacing_m),
                  load_true_path(info.id, info.true_path_count)};
  const std::string actual = route_checksum(out.map);
  if (actual != info.checksum) {
    throw DbError(DbErrorCode::kCorrupt, name + ": checksum mismatch: stored " + info.checksum +
                                             ", nodes give " + actual);
  }
  return out;
}

StoredRoute RouteRepository::load_version(std::int64_t route_id, int version) {
  sql::Transaction tx(conn_, sql::Transaction::Mode::kRead);  // one snapshot: header + nodes
  StoredRoute r = load(get_version(route_id, version));
  tx.commit();
  return r;
}

StoredRoute RouteRepository::load_version_id(std::int64_t version_id) {
  sql::Transaction tx(conn_, sql::Transaction::Mode::kRead);
  StoredRoute r = load(version_where("WHERE v.id = ?", version_id, 0));
  tx.commit();
  return r;
}

StoredRoute RouteRepository::load_latest(std::int64_t route_id) {
  const RouteInfo route = get_route(route_id);
  if (route.latest_version == 0) {
    throw DbError(DbErrorCode::kNotFound, "route '" + route.name + "' has no version");
  }
  return load_version(route_id, route.latest_version);
}

std::string RouteRepository::export_version(std::int64_t route_id, int version,
                                            RouteFormat format) {
  StoredRoute r = load_version(route_id, version);
  const RouteInfo route = get_route(route_id);
  RouteDocument doc{route.name, route.description, std::move(r.map), r.info.checksum,
                    r.info.scenario, std::move(r.true_path)};
  return export_route(doc, format);
}

VersionInfo RouteRepository::import_version(std::string_view text, RouteFormat format,
                                            std::string_view name) {
  RouteDocument doc = import_route(text, format);
  const std::string chosen = name.empty() ? doc.name : std::string(name);
  if (chosen.empty()) {
    throw DbError(DbErrorCode::kInvalidArgument, "name: the file has no name; give one");
  }
  return save_by_name(chosen, doc.description, doc.map, VersionSource::kImport,
                      Provenance{doc.scenario, doc.true_path});
}

}  // namespace magnav::db
