#pragma once
// What the server needs from storage: routes, versions, runs, samples, transitions, events.
// The SQLite implementation lives behind this interface (architecture: `RouteStore`); the
// in-memory one (memory_store.h) serves tests and runs without --db. Thread-safe: the REST
// handlers (io threads) and the db writer thread call it concurrently.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "db/run_sink.h"
#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::storage {

struct RouteInfo {
  std::int64_t id = 0;
  std::string name;
  std::string description;
  double created_unix_s = 0;
  std::string created;     // ISO-8601 UTC when the store keeps text (db); else from created_unix_s
  int latest_version = 0;  // 0: no version yet
  double length_m = 0;     // of the latest version
  std::size_t node_count = 0;
  std::string scenario = {};  // of the latest version: taught in it; empty = unknown
};

struct VersionInfo {
  int version = 0;
  double created_unix_s = 0;
  std::string created;
  std::size_t node_count = 0;
  double length_m = 0;
  std::string checksum;  // FNV-1a 64 of the node values, hex
  std::string scenario = {};  // the scenario it was taught in; empty = unknown
  std::size_t true_path_count = 0;  // poses of its true taught path (0: none)
};

struct RunStats {
  double distance_m = 0;
  double duration_s = 0;
  double mean_abs_lateral_error_m = nav::kNaN;  // ground truth, sim only
  double max_abs_lateral_error_m = nav::kNaN;
  // By the rules of nav/run_counts.h (the demo's): changes of the driving navigator, entries
  // into the core's obstacle stop, each navigator's share of the driving time.
  int switches = 0;
  int obstacle_stops = 0;
  std::array<double, 4> drive_share{};
};

struct RunInfo {
  std::int64_t id = 0;
  std::int64_t route_id = 0;
  int version = 0;
  std::string method;
  std::string scenario;
  std::uint64_t seed = 0;
  std::optional<int> day = std::nullopt;  // the scenario day it ran with (sim); absent: none
  double started_unix_s = 0;
  std::optional<double> ended_unix_s;
  std::string started, ended;  // ISO-8601 UTC when the store keeps text (db)
  std::string outcome;  // running, done, stopped, failed, estopped, interrupted (db/ names)
  RunStats stats;
};

struct TransitionRow {
  double t_s = 0;
  double d_m = 0;
  std::string from;  // navigator name or "none"
  std::string to;
  std::string reason;
};

struct EventRow {
  double t_s = 0;
  std::string id, severity, code, text;
  bool active = true;
};

// Where a version comes from besides its nodes.
struct RouteOrigin {
  std::string scenario = {};  // the scenario it was taught in; empty = unknown
  bool imported = false;  // from a route file (else taught)
};

enum class DeleteResult { kDeleted, kNotFound, kHasRuns };
// delete_run: kRunning for a run still recording (the active one, or one not yet closed).
enum class RunDeleteResult { kDeleted, kNotFound, kRunning };

class RouteStore {
 public:
  virtual ~RouteStore() = default;
  virtual std::vector<RouteInfo> list_routes() = 0;
  virtual std::optional<RouteInfo> get_route(std::int64_t id) = 0;
  virtual std::optional<RouteInfo> find_route(const std::string& name) = 0;
  virtual std::int64_t create_route(const std::string& name, const std::string& description) = 0;
  // False when the route does not exist.
  virtual bool update_route(std::int64_t id, const std::optional<std::string>& name,
                            const std::optional<std::string>& description) = 0;
  virtual DeleteResult delete_route(std::int64_t id, bool force) = 0;

  virtual std::vector<VersionInfo> list_versions(std::int64_t route_id) = 0;
  // Appends a version; returns its number. true_trajectory may be empty (imports; for a
  // route file, the true path it carries); origin: the scenario it was taught in, an import.
  virtual int add_version(std::int64_t route_id, const nav::RouteMap& map,
                          const std::vector<nav::Pose2>& true_trajectory,
                          const RouteOrigin& origin) = 0;
  int add_version(std::int64_t route_id, const nav::RouteMap& map,
                  const std::vector<nav::Pose2>& true_trajectory) {
    return add_version(route_id, map, true_trajectory, RouteOrigin{});
  }
  // Teach and import: creates the route when the name is new (with this description), else
  // appends a version, all or nothing (a failure leaves no route without a version). Returns
  // {route id, version}.
  struct SavedVersion {
    std::int64_t route_id = 0;
    int version = 0;
  };
  virtual SavedVersion save_route(const std::string& name, const std::string& description,
                                  const nav::RouteMap& map,
                                  const std::vector<nav::Pose2>& true_trajectory,
                                  const RouteOrigin& origin) = 0;
  SavedVersion save_route(const std::string& name, const std::string& description,
                          const nav::RouteMap& map, const std::vector<nav::Pose2>& true_trajectory) {
    return save_route(name, description, map, true_trajectory, RouteOrigin{});
  }
  virtual std::optional<nav::RouteMap> load_version(std::int64_t route_id, int version) = 0;
  virtual std::vector<nav::Pose2> load_trajectory(std::int64_t route_id, int version) = 0;

  virtual std::int64_t create_run(const RunInfo& run) = 0;
  virtual void finish_run(std::int64_t id, double ended_unix_s, const std::string& outcome,
                          const RunStats& stats) = 0;
  virtual std::vector<RunInfo> list_runs() = 0;
  virtual std::optional<RunInfo> get_run(std::int64_t id) = 0;
  // Runs left "running" by a crash become "interrupted"; returns how many.
  virtual int abort_open_runs(double now_unix_s) = 0;

  // Undoes create_run for a run that never started (the control loop refused it): false when
  // the run does not exist or has records.
  virtual bool discard_run(std::int64_t id) = 0;
  // Deletes a finished run with its samples, transitions and events (an operator's act);
  // a run whose outcome is still "running" is refused.
  virtual RunDeleteResult delete_run(std::int64_t id) = 0;

  // The one recording path of a run (db/run_sink.h): samples, transitions and events from the
  // runtime, and jobs (a run's end, a route save) that must not run on the control loop.
  virtual db::RunSink& run_sink() = 0;
  // What a run stored, every column (db::Sample), oldest first.
  virtual std::vector<db::Sample> samples(std::int64_t run_id) = 0;
  virtual std::vector<TransitionRow> transitions(std::int64_t run_id) = 0;
  // The events the run recorded (not the process-wide ones), oldest first.
  virtual std::vector<db::Event> run_events(std::int64_t run_id) = 0;
  virtual std::uint64_t stored_sample_count() = 0;
  virtual void flush() {}

  // The e-stop latch (db/safety_latch.h): durable when these return, throw when they cannot be.
  // A restart finds the robot e-stopped, with this reason, until an operator releases it.
  virtual void latch_estop(const std::string& reason) = 0;
  virtual void clear_estop_latch() = 0;
  virtual std::optional<std::string> estop_latch() = 0;  // the reason, when latched
};

std::string route_checksum(const nav::RouteMap& map);
// A stored transition as the API shows it (navigator names, "none" for no winner).
TransitionRow transition_row(const db::Transition& t);

}  // namespace magnav::storage
