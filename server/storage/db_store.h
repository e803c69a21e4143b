#pragma once
// RouteStore on the SQLite database of db/: one RouteRepository and one RunRepository, each
// behind its own mutex (a repository is used by one thread at a time), and the RunWriter: the
// run sink (its one writer thread commits samples, transitions, events and the posted jobs). True teach trajectories (sim reference for lateral error) are stored with their
// version (schema 7, route_true_path).
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "db/database.h"
#include "db/session_marker.h"
#include "server/storage/store.h"

namespace magnav::storage {

class DbStore : public RouteStore {
 public:
  // mark_session: the serving process (the one that drives) also keeps <path>.session, so that a
  // machine restart under it comes back e-stopped (db/session_marker.h); tools that only read or
  // export leave it off.
  DbStore(const std::string& path, const db::DbOptions& options, bool mark_session = false);
  ~DbStore() override;

  std::vector<RouteInfo> list_routes() override;
  std::optional<RouteInfo> get_route(std::int64_t id) override;
  std::optional<RouteInfo> find_route(const std::string& name) override;
  std::int64_t create_route(const std::string& name, const std::string& description) override;
  bool update_route(std::int64_t id, const std::optional<std::string>& name,
                    const std::optional<std::string>& description) override;
  DeleteResult delete_route(std::int64_t id, bool force) override;
  std::vector<VersionInfo> list_versions(std::int64_t route_id) override;
  using RouteStore::add_version;
  using RouteStore::save_route;
  int add_version(std::int64_t route_id, const nav::RouteMap& map,
                  const std::vector<nav::Pose2>& true_trajectory,
                  const RouteOrigin& origin) override;
  SavedVersion save_route(const std::string& name, const std::string& description,
                          const nav::RouteMap& map, const std::vector<nav::Pose2>& true_trajectory,
                          const RouteOrigin& origin) override;
  std::optional<nav::RouteMap> load_version(std::int64_t route_id, int version) override;
  std::vector<nav::Pose2> load_trajectory(std::int64_t route_id, int version) override;
  std::int64_t create_run(const RunInfo& run) override;
  void finish_run(std::int64_t id, double ended_unix_s, const std::string& outcome,
                  const RunStats& stats) override;
  std::vector<RunInfo> list_runs() override;
  std::optional<RunInfo> get_run(std::int64_t id) override;
  int abort_open_runs(double now_unix_s) override;
  bool discard_run(std::int64_t id) override;
  RunDeleteResult delete_run(std::int64_t id) override;
  db::RunSink& run_sink() override { return *writer_; }
  std::vector<db::Sample> samples(std::int64_t run_id) override;
  std::vector<TransitionRow> transitions(std::int64_t run_id) override;
  std::vector<db::Event> run_events(std::int64_t run_id) override;
  std::uint64_t stored_sample_count() override;
  void flush() override;
  void latch_estop(const std::string& reason) override;
  void clear_estop_latch() override;
  std::optional<std::string> estop_latch() override;

 private:
  db::Database database_;
  std::mutex routes_mutex_;
  db::RouteRepository routes_;
  std::mutex runs_mutex_;
  db::RunRepository runs_;
  std::unique_ptr<db::RunWriter> writer_;
  std::uint64_t samples_at_start_ = 0;
  std::mutex latch_mutex_;
  // serve only (the process that drives): the previous session's end; a machine restart under a
  // running server latches (session_marker.h) until the release clears it (latch_mutex_).
  std::unique_ptr<db::SessionMarker> session_;
  bool restart_latched_ = false;
  db::SafetyLatchRepository latch_;
  // The latch's fdatasync runs on its own thread right after each write: an e-stop is
  // acknowledged once written (crash-safe), durable against a power loss one sync later.
  void request_latch_sync();
  void throw_latch_sync_error();
  void latch_sync_loop();
  std::mutex sync_mutex_;
  std::condition_variable sync_cv_;
  bool sync_pending_ = false, sync_stop_ = false;
  std::string sync_error_;  // a failed sync, reported by the next latch write
  std::thread syncer_;
};

}  // namespace magnav::storage
