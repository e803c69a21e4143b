#pragma once
// RouteStore in memory: tests, and `magnav serve` without a database. One mutex, no I/O.
#include <map>
#include <mutex>

#include "server/api/store.h"

namespace magnav::api {

class MemoryStore final : public RouteStore {
 public:
  std::vector<RouteInfo> list_routes() override;
  std::optional<RouteInfo> get_route(std::int64_t id) override;
  std::optional<RouteInfo> find_route(const std::string& name) override;
  std::int64_t create_route(const std::string& name, const std::string& description) override;
  bool update_route(std::int64_t id, const std::optional<std::string>& name,
                    const std::optional<std::string>& description) override;
  DeleteResult delete_route(std::int64_t id, bool force) override;
  std::vector<VersionInfo> list_versions(std::int64_t route_id) override;
  int add_version(std::int64_t route_id, const nav::RouteMap& map,
                  const std::vector<nav::Pose2>& true_trajectory) override;
  SavedVersion save_route(const std::string& name, const std::string& description,
                          const nav::RouteMap& map,
                          const std::vector<nav::Pose2>& true_trajectory) override;
  std::optional<nav::RouteMap> load_version(std::int64_t route_id, int version) override;
  std::vector<nav::Pose2> load_trajectory(std::int64_t route_id, int version) override;
  std::int64_t create_run(const RunInfo& run) override;
  void finish_run(std::int64_t id, double ended_unix_s, const std::string& outcome,
                  const RunStats& stats) override;
  std::vector<RunInfo> list_runs() override;
  std::optional<RunInfo> get_run(std::int64_t id) override;
  int abort_open_runs(double now_unix_s) override;
  void append_samples(std::int64_t run_id, const std::vector<SampleRow>& rows) override;
  void append_transitions(std::int64_t run_id, const std::vector<TransitionRow>& rows) override;
  void append_events(std::int64_t run_id, const std::vector<EventRow>& rows) override;
  std::vector<SampleRow> samples(std::int64_t run_id) override;
  std::vector<TransitionRow> transitions(std::int64_t run_id) override;
  std::uint64_t stored_sample_count() override;
  void latch_estop(const std::string& reason) override;
  void clear_estop_latch() override;
  std::optional<std::string> estop_latch() override;

 private:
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
                            const std::vector<nav::Pose2>& true_trajectory);
  struct Run {
    RunInfo info;
    std::vector<SampleRow> samples;
    std::vector<TransitionRow> transitions;
    std::vector<EventRow> events;
  };
  RouteInfo summary(const Route& r) const;
  std::mutex mutex_;
  std::optional<std::string> estop_latch_;  // lives as long as the store (a process without --db)
  std::map<std::int64_t, Route> routes_;
  std::map<std::int64_t, Run> runs_;
  std::int64_t next_route_id_ = 1;
  std::int64_t next_run_id_ = 1;
  std::uint64_t sample_count_ = 0;
};

}  // namespace magnav::api
