#include "db/run_repository.h"

#include "db/sample_columns.h"

#include <bit>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

namespace magnav::db {

namespace {

constexpr const char* kRunColumns =
    "SELECT r.id, v.route_id, v.version, r.route_version_id, r.method, coalesce(r.scenario, ''), "
    "r.seed, r.started, coalesce(r.ended, ''), r.outcome, r.stats, r.day FROM runs r "
    "JOIN route_versions v ON v.id = r.route_version_id ";

RunInfo read_run(const sql::Statement& s) {
  RunInfo r;
  r.id = s.column_int(0);
  r.route_id = s.column_int(1);
  r.version = static_cast<int>(s.column_int(2));
  r.route_version_id = s.column_int(3);
  r.method = s.column_text(4);
  r.scenario = s.column_text(5);
  if (auto seed = s.column_optional_int(6)) r.seed = std::bit_cast<std::uint64_t>(*seed);
  r.started = s.column_text(7);
  r.ended = s.column_text(8);
  r.outcome = s.column_text(9);
  r.stats_json = s.column_text(10);
  if (auto day = s.column_optional_int(11)) r.day = static_cast<int>(*day);
  return r;
}

}  // namespace

RunRepository::RunRepository(const std::string& path, const DbOptions& options)
    : conn_(path, sql::Durability::kFull, options.busy_timeout_seconds, /*create=*/false) {}

std::int64_t RunRepository::create_run(const RunSpec& spec) {
  nav::Method method;
  if (!nav::parse_method(spec.method, &method)) {
    throw DbError(DbErrorCode::kInvalidArgument, "method: unknown method '" + spec.method + "'");
  }
  sql::Transaction tx(conn_);
  {
    sql::Statement v(conn_, "SELECT 1 FROM route_versions WHERE id = ?");
    v.bind(1, spec.route_version_id);
    if (!v.step()) {
      throw DbError(DbErrorCode::kNotFound,
                    "no route version with id " + std::to_string(spec.route_version_id));
    }
  }
  sql::Statement s(conn_,
                   "INSERT INTO runs(route_version_id, method, scenario, seed, day) "
                   "VALUES(?,?,?,?,?)");
  s.bind(1, spec.route_version_id).bind(2, spec.method);
  if (spec.scenario.empty()) {
    s.bind_null(3);
  } else {
    s.bind(3, spec.scenario);
  }
  if (spec.seed) {
    s.bind(4, std::bit_cast<std::int64_t>(*spec.seed));  // all 64 bits, read back as uint64
  } else {
    s.bind_null(4);
  }
  if (spec.day) {
    s.bind(5, static_cast<std::int64_t>(*spec.day));
  } else {
    s.bind_null(5);
  }
  s.run();
  const std::int64_t id = conn_.last_insert_rowid();
  tx.commit();
  return id;
}

void RunRepository::finish_run(std::int64_t run_id, std::string_view outcome,
                               std::string_view stats_json) {
  if (outcome == "running" ||
      (outcome != "done" && outcome != "stopped" && outcome != "failed" &&
       outcome != "estopped" && outcome != "interrupted")) {
    throw DbError(DbErrorCode::kInvalidArgument,
                  "outcome: expected done, stopped, failed, estopped or interrupted, got '" +
                      std::string(outcome) + "'");
  }
  if (!nlohmann::json::accept(stats_json) || !nlohmann::json::parse(stats_json).is_object()) {
    throw DbError(DbErrorCode::kInvalidArgument, "stats: not a JSON object");
  }
  sql::Transaction tx(conn_);
  sql::Statement s(conn_,
                   "UPDATE runs SET outcome = ?, stats = ?, "
                   "ended = strftime('%Y-%m-%dT%H:%M:%fZ','now') WHERE id = ?");
  s.bind(1, outcome).bind(2, stats_json).bind(3, run_id);
  s.run();
  if (conn_.changes() == 0) {
    throw DbError(DbErrorCode::kNotFound, "no run with id " + std::to_string(run_id));
  }
  tx.commit();
}

int RunRepository::mark_interrupted_runs() {
  sql::Transaction tx(conn_);
  conn_.exec(
      "UPDATE runs SET outcome = 'interrupted', ended = strftime('%Y-%m-%dT%H:%M:%fZ','now') "
      "WHERE outcome = 'running'");
  const int n = conn_.changes();
  tx.commit();
  return n;
}

std::vector<RunInfo> RunRepository::list_runs(std::optional<std::int64_t> route_id) {
  sql::Statement s(conn_, std::string(kRunColumns) +
                              (route_id ? "WHERE v.route_id = ? ORDER BY r.id" : "ORDER BY r.id"));
  if (route_id) s.bind(1, *route_id);
  std::vector<RunInfo> out;
  while (s.step()) out.push_back(read_run(s));
  return out;
}

RunInfo RunRepository::get_run(std::int64_t run_id) {
  sql::Statement s(conn_, std::string(kRunColumns) + "WHERE r.id = ?");
  s.bind(1, run_id);
  if (!s.step()) throw DbError(DbErrorCode::kNotFound, "no run with id " + std::to_string(run_id));
  return read_run(s);
}

bool RunRepository::discard_run(std::int64_t run_id) {
  sql::Transaction tx(conn_);
  sql::Statement s(conn_,
                   "DELETE FROM runs WHERE id = ? AND outcome = 'running' AND NOT EXISTS "
                   "(SELECT 1 FROM run_samples WHERE run_id = ?)");
  s.bind(1, run_id).bind(2, run_id);
  s.run();
  const bool deleted = conn_.changes() > 0;
  tx.commit();
  return deleted;
}

void RunRepository::delete_run(std::int64_t run_id) {
  sql::Transaction tx(conn_);
  const RunInfo run = get_run(run_id);
  if (run.outcome == "running")
    throw DbError(DbErrorCode::kConflict, "run " + std::to_string(run_id) + " is still running: stop it first");
  sql::Statement s(conn_, "DELETE FROM runs WHERE id = ?");
  s.bind(1, run_id);
  s.run();
  tx.commit();
}

std::vector<Sample> RunRepository::samples(std::int64_t run_id, std::int64_t from_seq,
                                           std::int64_t limit) {
  const auto& columns = sample_columns();
  sql::Statement s(conn_, "SELECT " + sample_column_list() +
                              " FROM run_samples WHERE run_id = ? AND seq >= ? ORDER BY seq LIMIT ?");
  s.bind(1, run_id).bind(2, from_seq).bind(3, limit);
  std::vector<Sample> out;
  while (s.step()) {
    Sample x;
    for (std::size_t c = 0; c < columns.size(); ++c) columns[c].read(s, static_cast<int>(c), x);
    out.push_back(x);
  }
  return out;
}

std::int64_t RunRepository::sample_count(std::int64_t run_id) {
  sql::Statement s(conn_, "SELECT count(*) FROM run_samples WHERE run_id = ?");
  s.bind(1, run_id);
  s.step();
  return s.column_int(0);
}

std::vector<Transition> RunRepository::transitions(std::int64_t run_id) {
  sql::Statement s(conn_,
                   "SELECT seq, t_s, d_m, coalesce(from_navigator, ''), "
                   "coalesce(to_navigator, ''), reason FROM run_transitions WHERE run_id = ? "
                   "ORDER BY seq");
  s.bind(1, run_id);
  std::vector<Transition> out;
  while (s.step()) {
    out.push_back(Transition{run_id, s.column_int(0), s.column_double(1), s.column_double(2),
                             navigator_id(s.column_text(3)), navigator_id(s.column_text(4)),
                             s.column_text(5)});
  }
  return out;
}

std::vector<Event> RunRepository::events(std::optional<std::int64_t> run_id,
                                         std::int64_t limit) {
  sql::Statement s(conn_, std::string("SELECT run_id, t_s, severity, code, text, created FROM "
                                      "events WHERE ") +
                              (run_id ? "run_id = ?" : "run_id IS NULL") +
                              " ORDER BY id LIMIT ?");
  int i = 1;
  if (run_id) s.bind(i++, *run_id);
  s.bind(i, limit);
  std::vector<Event> out;
  while (s.step()) {
    Event e;
    e.run_id = s.column_optional_int(0);
    e.t_s = s.column_double(1);
    e.severity = parse_severity(s.column_text(2));
    e.code = s.column_text(3);
    e.text = s.column_text(4);
    e.created = s.column_text(5);
    out.push_back(std::move(e));
  }
  return out;
}

namespace {

std::string num(double v) {
  if (std::isnan(v)) return {};
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

nlohmann::json jnum(double v) {
  return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v);
}

nlohmann::json jname(std::uint8_t id) {
  auto n = navigator_name(id);
  return n ? nlohmann::json(std::string(*n)) : nlohmann::json(nullptr);
}

}  // namespace

std::string samples_to_csv(const std::vector<Sample>& samples) {
  // The table's columns without run_id (the file is one run's).
  const auto& columns = sample_columns();
  std::string out;
  for (std::size_t c = 1; c < columns.size(); ++c) out += (c > 1 ? "," : "") + columns[c].name;
  out += '\n';
  for (const Sample& s : samples) {
    for (std::size_t c = 1; c < columns.size(); ++c) out += (c > 1 ? "," : "") + columns[c].text(s);
    out += '\n';
  }
  return out;
}

std::string samples_to_json(const std::vector<Sample>& samples) {
  nlohmann::json arr = nlohmann::json::array();
  for (const Sample& s : samples) {
    arr.push_back({{"seq", s.seq},
                   {"t_s", jnum(s.t_s)},
                   {"d_m", jnum(s.d_m)},
                   {"node_index", s.node_index},
                   {"x_m", jnum(s.x_m)},
                   {"y_m", jnum(s.y_m)},
                   {"theta_rad", jnum(s.theta_rad)},
                   {"true_x_m", jnum(s.true_x_m)},
                   {"true_y_m", jnum(s.true_y_m)},
                   {"lateral_error_m", jnum(s.lateral_error_m)},
                   {"winner", jname(s.winner)},
                   {"priorities",
                    {jnum(s.priority[0]), jnum(s.priority[1]), jnum(s.priority[2]),
                     jnum(s.priority[3])}},
                   {"pm", jnum(s.pm)},
                   {"dgl_m", jnum(s.dgl_m)},
                   {"dgr_m", jnum(s.dgr_m)},
                   {"v_mps", jnum(s.v_mps)},
                   {"omega_radps", jnum(s.omega_radps)},
                   {"stop", std::string(nav::to_string(s.stop))},
                   {"confidence", jnum(s.confidence)},
                   {"true_along_m", jnum(s.true_along_m)}});
  }
  return arr.dump();
}

std::string transitions_to_csv(const std::vector<Transition>& transitions) {
  std::string out = "seq,t_s,d_m,from,to,reason\n";
  for (const Transition& t : transitions) {
    std::string r = "\"";  // RFC 4180: quoted, inner quotes doubled
    for (char c : t.reason) r += c == '"' ? std::string("\"\"") : std::string(1, c);
    r += '"';
    out += std::to_string(t.seq) + ',' + num(t.t_s) + ',' + num(t.d_m) + ',' +
           std::string(navigator_name(t.from).value_or("")) + ',' +
           std::string(navigator_name(t.to).value_or("")) + ',' + r + '\n';
  }
  return out;
}

std::string transitions_to_json(const std::vector<Transition>& transitions) {
  nlohmann::json arr = nlohmann::json::array();
  for (const Transition& t : transitions) {
    arr.push_back({{"seq", t.seq},
                   {"t_s", jnum(t.t_s)},
                   {"d_m", jnum(t.d_m)},
                   {"from", jname(t.from)},
                   {"to", jname(t.to)},
                   {"reason", t.reason}});
  }
  return arr.dump();
}

}  // namespace magnav::db
