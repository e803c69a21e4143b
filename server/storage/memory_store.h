#pragma once
// RouteStore in memory: tests, and `magnav serve` without a database. One mutex, no I/O. Its
// run sink stores records at once (a posted job runs on the calling thread); a sample offered
// while a reader holds the tables waits in a bounded buffer instead (never blocks the loop).
#include <atomic>
#include <functional>
#include <map>
#include <mutex>

#include "server/storage/store.h"

namespace magnav::storage {

class MemoryStore : public RouteStore, private db::RunSink {
 public:
  explicit MemoryStore(std::size_t pending_capacity = 8192) : pending_capacity_(pending_capacity) {}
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
  db::RunSink& run_sink() override { return *this; }
  std::vector<db::Sample> samples(std::int64_t run_id) override;
  std::vector<db::Event> run_events(std::int64_t run_id) override;
  std::vector<TransitionRow> transitions(std::int64_t run_id) override;
  std::uint64_t stored_sample_count() override;
  void latch_estop(const std::string& reason) override;
  void clear_estop_latch() override;
  std::optional<std::string> estop_latch() override;

 private:
  // db::RunSink.
  bool offer_sample(const db::Sample& sample) override;
  void record_transition(db::Transition transition) override;
  void record_event(db::Event event) override;
  void post(std::function<void()> job) override;
  void flush() override;
  std::uint64_t samples_dropped() const override { return dropped_.load(); }
  std::size_t samples_queued() const override;
  void set_failure_hook(std::function<void(const std::string&)> hook) override;
  void merge_pending();  // mutex_ held

  struct Version {
    VersionInfo info;
    nav::RouteMap map;
    std::vector<nav::Pose2> trajectory;
  };
  struct Route {
    RouteInfo info;
    std::vector<Version> versions;
  };
  // Appends the next version to r (mutex_ held); returns its number.
  static int append_version(Route& r, const nav::RouteMap& map,
                            const std::vector<nav::Pose2>& true_trajectory,
                            const std::string& scenario);
  struct Run {
    RunInfo info;
    std::vector<db::Sample> samples;
    std::vector<db::Transition> transitions;
    std::vector<db::Event> events;
  };
  RouteInfo summary(const Route& r) const;
  std::mutex mutex_;
  std::optional<std::string> estop_latch_;  // lives as long as the store (a process without --db)
  std::map<std::int64_t, Route> routes_;
  std::map<std::int64_t, Run> runs_;
  std::int64_t next_route_id_ = 1;
  std::int64_t next_run_id_ = 1;
  std::uint64_t sample_count_ = 0;
  // Samples offered while mutex_ was taken (producer and mergers, briefly).
  mutable std::mutex pending_mutex_;
  std::vector<db::Sample> pending_;
  std::size_t pending_capacity_;
  std::atomic<std::uint64_t> dropped_{0};
  std::function<void(const std::string&)> failure_hook_;
};

}  // namespace magnav::storage
