#include "server/storage/db_store.h"

#include <nlohmann/json.hpp>

#include "db/error.h"

namespace magnav::storage {

using nlohmann::json;

namespace {

RouteInfo from_db(const db::RouteInfo& r) {
  RouteInfo o;
  o.id = r.id;
  o.name = r.name;
  o.description = r.description;
  o.created = r.created;
  o.latest_version = r.latest_version;
  o.length_m = r.length_m;
  o.node_count = r.node_count;
  o.scenario = r.scenario;
  return o;
}

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double get_num(const json& j, const char* k) {
  auto it = j.find(k);
  return it != j.end() && it->is_number() ? it->get<double>() : nav::kNaN;
}

std::string stats_to_json(const RunStats& s) {
  json j = {{"distance_m", num(s.distance_m)},
            {"duration_s", num(s.duration_s)},
            {"mean_abs_lateral_error_m", num(s.mean_abs_lateral_error_m)},
            {"max_abs_lateral_error_m", num(s.max_abs_lateral_error_m)},
            {"switches", s.switches},
            {"obstacle_stops", s.obstacle_stops},
            {"drive_share", {s.drive_share[0], s.drive_share[1], s.drive_share[2], s.drive_share[3]}}};
  return j.dump();
}

RunStats stats_from_json(const std::string& text) {
  RunStats s;
  const json j = json::parse(text, nullptr, false);
  if (!j.is_object()) return s;
  s.distance_m = get_num(j, "distance_m");
  s.duration_s = get_num(j, "duration_s");
  s.mean_abs_lateral_error_m = get_num(j, "mean_abs_lateral_error_m");
  s.max_abs_lateral_error_m = get_num(j, "max_abs_lateral_error_m");
  if (j.contains("switches") && j["switches"].is_number_integer()) s.switches = j["switches"];
  if (j.contains("obstacle_stops") && j["obstacle_stops"].is_number_integer()) s.obstacle_stops = j["obstacle_stops"];
  if (j.contains("drive_share") && j["drive_share"].is_array() && j["drive_share"].size() == 4)
    for (std::size_t i = 0; i < 4; ++i)
      if (j["drive_share"][i].is_number()) s.drive_share[i] = j["drive_share"][i];
  return s;
}

// A taught version without a true trajectory is marked an import, as before schema 7.
db::VersionSource source_of(const RouteOrigin& origin, const std::vector<nav::Pose2>& truth) {
  return origin.imported || truth.empty() ? db::VersionSource::kImport : db::VersionSource::kTeach;
}

RunInfo from_db(const db::RunInfo& r) {
  RunInfo o;
  o.id = r.id;
  o.route_id = r.route_id;
  o.version = r.version;
  o.method = r.method;
  o.scenario = r.scenario;
  o.seed = r.seed.value_or(0);
  o.day = r.day;
  o.started = r.started;
  o.ended = r.ended;
  o.outcome = r.outcome;
  o.stats = stats_from_json(r.stats_json);
  return o;
}

}  // namespace

DbStore::DbStore(const std::string& path, const db::DbOptions& options, bool mark_session)
    : database_(path, options), routes_(database_.routes()), runs_(database_.runs()),
      writer_(database_.make_writer()),
      session_(mark_session ? std::make_unique<db::SessionMarker>(path) : nullptr),
      restart_latched_(session_ && session_->restart_reason()), latch_(database_.safety_latch()),
      syncer_([this] { latch_sync_loop(); }) {}

DbStore::~DbStore() {
  if (writer_) writer_->flush();
  {
    std::lock_guard lock(sync_mutex_);
    sync_stop_ = true;  // after a last sync of what is pending
  }
  sync_cv_.notify_all();
  syncer_.join();
}

void DbStore::request_latch_sync() {
  {
    std::lock_guard lock(sync_mutex_);
    sync_pending_ = true;
  }
  sync_cv_.notify_all();
}

void DbStore::latch_sync_loop() {
  std::unique_lock lock(sync_mutex_);
  for (;;) {
    sync_cv_.wait(lock, [this] { return sync_pending_ || sync_stop_; });
    if (!sync_pending_) return;  // stopping, nothing left
    sync_pending_ = false;
    lock.unlock();
    std::string error;
    try {
      latch_.sync();  // beside a write of the next state: fdatasync and pwrite may overlap
    } catch (const std::exception& e) {
      error = e.what();
    }
    lock.lock();
    if (!error.empty()) sync_error_ = error;
  }
}

std::vector<RouteInfo> DbStore::list_routes() {
  std::lock_guard lock(routes_mutex_);
  std::vector<RouteInfo> out;
  for (const auto& r : routes_.list_routes()) out.push_back(from_db(r));
  return out;
}

std::optional<RouteInfo> DbStore::get_route(std::int64_t id) {
  std::lock_guard lock(routes_mutex_);
  try {
    return from_db(routes_.get_route(id));
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return std::nullopt;
    throw;
  }
}

std::optional<RouteInfo> DbStore::find_route(const std::string& name) {
  std::lock_guard lock(routes_mutex_);
  auto r = routes_.find_route(name);
  if (!r) return std::nullopt;
  return from_db(*r);
}

std::int64_t DbStore::create_route(const std::string& name, const std::string& description) {
  std::lock_guard lock(routes_mutex_);
  return routes_.create_route(name, description);
}

bool DbStore::update_route(std::int64_t id, const std::optional<std::string>& name,
                           const std::optional<std::string>& description) {
  std::lock_guard lock(routes_mutex_);
  try {
    routes_.update_route(id, name, description);
    return true;
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return false;
    throw;
  }
}

DeleteResult DbStore::delete_route(std::int64_t id, bool force) {
  std::lock_guard lock(routes_mutex_);
  try {
    routes_.delete_route(id, force);
    return DeleteResult::kDeleted;
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return DeleteResult::kNotFound;
    if (e.code() == db::DbErrorCode::kConflict) return DeleteResult::kHasRuns;
    throw;
  }
}

std::vector<VersionInfo> DbStore::list_versions(std::int64_t route_id) {
  std::lock_guard lock(routes_mutex_);
  std::vector<VersionInfo> out;
  for (const auto& v : routes_.list_versions(route_id)) {
    VersionInfo o;
    o.version = v.version;
    o.created = v.created;
    o.node_count = v.node_count;
    o.length_m = v.length_m;
    o.checksum = v.checksum;
    o.scenario = v.scenario;
    o.true_path_count = v.true_path_count;
    out.push_back(std::move(o));
  }
  return out;
}

int DbStore::add_version(std::int64_t route_id, const nav::RouteMap& map,
                         const std::vector<nav::Pose2>& true_trajectory,
                         const RouteOrigin& origin) {
  std::lock_guard lock(routes_mutex_);
  return routes_.save_version(route_id, map, source_of(origin, true_trajectory),
                              {origin.scenario, true_trajectory})
      .version;
}

RouteStore::SavedVersion DbStore::save_route(const std::string& name, const std::string& description,
                                             const nav::RouteMap& map,
                                             const std::vector<nav::Pose2>& true_trajectory,
                                             const RouteOrigin& origin) {
  std::lock_guard lock(routes_mutex_);
  const db::VersionInfo v = routes_.save_by_name(name, description, map,
                                                 source_of(origin, true_trajectory),
                                                 {origin.scenario, true_trajectory});
  return {v.route_id, v.version};
}

std::optional<nav::RouteMap> DbStore::load_version(std::int64_t route_id, int version) {
  std::lock_guard lock(routes_mutex_);
  try {
    return routes_.load_version(route_id, version).map;
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return std::nullopt;
    throw;
  }
}

std::vector<nav::Pose2> DbStore::load_trajectory(std::int64_t route_id, int version) {
  std::lock_guard lock(routes_mutex_);
  try {
    return routes_.load_version(route_id, version).true_path;
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return {};
    throw;
  }
}

std::int64_t DbStore::create_run(const RunInfo& run) {
  db::RunSpec spec;
  {
    std::lock_guard lock(routes_mutex_);
    spec.route_version_id = routes_.get_version(run.route_id, run.version).id;
  }
  spec.method = run.method;
  spec.scenario = run.scenario;
  spec.seed = run.seed;
  spec.day = run.day;
  std::lock_guard lock(runs_mutex_);
  return runs_.create_run(spec);
}

void DbStore::finish_run(std::int64_t id, double, const std::string& outcome, const RunStats& stats) {
  if (writer_) writer_->flush();  // the run's rows first
  std::lock_guard lock(runs_mutex_);
  runs_.finish_run(id, outcome, stats_to_json(stats));
}

std::vector<RunInfo> DbStore::list_runs() {
  std::lock_guard lock(runs_mutex_);
  std::vector<RunInfo> out;
  for (const auto& r : runs_.list_runs()) out.push_back(from_db(r));
  return out;
}

std::optional<RunInfo> DbStore::get_run(std::int64_t id) {
  std::lock_guard lock(runs_mutex_);
  try {
    return from_db(runs_.get_run(id));
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return std::nullopt;
    throw;
  }
}

int DbStore::abort_open_runs(double) {
  std::lock_guard lock(runs_mutex_);
  return runs_.mark_interrupted_runs();
}

bool DbStore::discard_run(std::int64_t id) {
  std::lock_guard lock(runs_mutex_);
  return runs_.discard_run(id);
}

RunDeleteResult DbStore::delete_run(std::int64_t id) {
  std::lock_guard lock(runs_mutex_);
  try {
    runs_.delete_run(id);
    return RunDeleteResult::kDeleted;
  } catch (const db::DbError& e) {
    if (e.code() == db::DbErrorCode::kNotFound) return RunDeleteResult::kNotFound;
    if (e.code() == db::DbErrorCode::kConflict) return RunDeleteResult::kRunning;
    throw;
  }
}

std::vector<db::Sample> DbStore::samples(std::int64_t run_id) {
  std::lock_guard lock(runs_mutex_);
  return runs_.samples(run_id);
}

std::vector<TransitionRow> DbStore::transitions(std::int64_t run_id) {
  std::lock_guard lock(runs_mutex_);
  std::vector<TransitionRow> out;
  for (const auto& t : runs_.transitions(run_id)) out.push_back(transition_row(t));
  return out;
}

std::vector<db::Event> DbStore::run_events(std::int64_t run_id) {
  std::lock_guard lock(runs_mutex_);
  return runs_.events(run_id, 1000000);
}

std::uint64_t DbStore::stored_sample_count() { return writer_ ? writer_->stats().samples_written : 0; }

void DbStore::flush() {
  if (writer_) writer_->flush();
}

void DbStore::latch_estop(const std::string& reason) {
  std::lock_guard lock(latch_mutex_);
  latch_.latch(reason);
  request_latch_sync();
  throw_latch_sync_error();
}

void DbStore::clear_estop_latch() {
  std::lock_guard lock(latch_mutex_);
  latch_.clear();
  restart_latched_ = false;
  request_latch_sync();
  throw_latch_sync_error();
}

void DbStore::throw_latch_sync_error() {
  std::string error;
  {
    std::lock_guard lock(sync_mutex_);
    error.swap(sync_error_);
  }
  // Written all the same (a crash does not lose it); the disk refused the previous sync.
  if (!error.empty()) throw db::DbError(db::DbErrorCode::kIo, "written, but an earlier sync failed: " + error);
}

std::optional<std::string> DbStore::estop_latch() {
  std::lock_guard lock(latch_mutex_);
  auto l = latch_.load();
  if (l) return l->reason + " (since " + l->since + ")";
  // The latch file may have lost a last write with the machine (session_marker.h).
  if (restart_latched_) return session_->restart_reason();
  return std::nullopt;
}

}  // namespace magnav::storage
