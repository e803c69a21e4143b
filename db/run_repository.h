#pragma once
// Runs and what they recorded. Creating and finishing a run are synchronous, durable commits
// (synchronous=FULL) on this repository's own connection; samples, transitions and events are
// written by the RunWriter thread (run_writer.h) and read back here. One thread at a time per
// repository; make one per thread. Errors: DbError.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "db/options.h"
#include "db/run_types.h"
#include "db/sqlite.h"

namespace magnav::db {

struct RunSpec {
  std::int64_t route_version_id = 0;   // VersionInfo::id
  std::string method;                  // "dcs", "odometry", ... (nav::parse_method names)
  std::string scenario;                // empty: not a simulation
  std::optional<std::uint64_t> seed;   // simulation seed
  std::optional<int> day = std::nullopt;  // simulation: the scenario's day (schema 7)
};

struct RunInfo {
  std::int64_t id = 0;
  std::int64_t route_id = 0;
  int version = 0;
  std::int64_t route_version_id = 0;
  std::string method;
  std::string scenario;
  std::optional<std::uint64_t> seed;
  std::optional<int> day = std::nullopt;  // absent: not recorded (runs before schema 7)
  std::string started;                 // ISO-8601 UTC
  std::string ended;                   // empty while running
  std::string outcome;                 // running, done, stopped, failed, estopped, interrupted
  std::string stats_json;              // a JSON object, "{}" by default
};

class RunRepository {
 public:
  RunRepository(const std::string& path, const DbOptions& options);

  // kNotFound when the version does not exist, kInvalidArgument for an unknown method.
  std::int64_t create_run(const RunSpec& spec);
  // outcome: one of done, stopped, failed, estopped, interrupted; stats: a JSON object.
  void finish_run(std::int64_t run_id, std::string_view outcome, std::string_view stats_json);
  // Deletes a run that is still 'running' and has no samples (it never started: the control
  // loop refused it). False when there is no such run.
  bool discard_run(std::int64_t run_id);
  // Deletes a finished run (outcome not 'running') with its samples, transitions and events
  // (ON DELETE CASCADE). kNotFound when there is no such run, kConflict while it is running.
  void delete_run(std::int64_t run_id);
  // Runs still 'running' (left so by a crash) become 'interrupted'; returns how many. Call once
  // at start-up, before any run starts.
  int mark_interrupted_runs();

  std::vector<RunInfo> list_runs(std::optional<std::int64_t> route_id = std::nullopt);
  RunInfo get_run(std::int64_t run_id);  // kNotFound

  // Samples with seq in [from_seq, from_seq + limit).
  std::vector<Sample> samples(std::int64_t run_id, std::int64_t from_seq = 0,
                              std::int64_t limit = INT64_MAX);
  std::int64_t sample_count(std::int64_t run_id);
  std::vector<Transition> transitions(std::int64_t run_id);
  // Events of a run, or all events not tied to a run (nullopt), oldest first.
  std::vector<Event> events(std::optional<std::int64_t> run_id, std::int64_t limit = 10000);

 private:
  sql::Connection conn_;
};

// Text forms of what the server serves at /runs/{id}/samples and /transitions.
std::string samples_to_csv(const std::vector<Sample>& samples);
std::string samples_to_json(const std::vector<Sample>& samples);
std::string transitions_to_csv(const std::vector<Transition>& transitions);
std::string transitions_to_json(const std::vector<Transition>& transitions);

}  // namespace magnav::db
