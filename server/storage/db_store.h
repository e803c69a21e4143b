#pragma once
// RouteStore on the SQLite database of db/: one RouteRepository and one RunRepository, each
// behind its own mutex (a repository is used by one thread at a time), and the RunWriter: the
// run sink (its one writer thread commits samples, transitions, events and the posted jobs). True teach trajectories (sim reference for lateral error) are stored with their
// version (schema 7, route_true_path).
#include <map>
#include <memory>
#include <mutex>

#include "db/database.h"
#include "server/storage/store.h"

namespace magnav::storage {

class DbStore : public RouteStore {
 public:
  DbStore(const std::string& path, const db::DbOptions& options);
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
  db::SafetyLatchRepository latch_;
};

}  // namespace magnav::storage
