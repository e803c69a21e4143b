#pragma once
// Internal to `magnav serve` (serve*.cc): the phases run_serve calls in turn, parse, overrides,
// backend, store, serve. Each phase that can fail returns the exit status to stop with (having
// printed why), or nullopt to go on.
#include <memory>
#include <optional>
#include <string>

#include "nav/route_map.h"
#include "server/cli/commands.h"
#include "server/config/config.h"
#include "server/drivers/replay/route_log.h"
#include "server/drivers/sim/simulator.h"
#include "server/runtime/runtime.h"
#include "server/storage/store.h"

namespace magnav::cli {

extern const char* const kServeUsage;

// The command line of `magnav serve`.
struct ServeArgs {
  std::string config_path = "config/magnav.json";
  std::string listen, db_path, scenario_arg;
  double speed = -1;  // > 0: --speed given
  bool no_auto_teach = false;
  std::string replay_teach, replay_repeat;
  bool azimuth_clockwise = false;
  std::string robot_file;
  bool replaying() const { return !replay_teach.empty() || !replay_repeat.empty(); }
};

// What the robot is: a real one (--robot), a recording (--replay-*), a simulated scenario, or
// nothing (no usable scenario).
struct ServeBackend {
  std::optional<runtime::RobotBackend> robot;
  std::shared_ptr<const replay::RouteLog> repeat_log;  // replay: the log each run plays
  std::optional<nav::RouteMap> replay_map;             // replay: the taught route
  std::shared_ptr<const sim::Scenario> scenario;
  std::string scenario_path;
  std::string scenario_label;  // what the dashboard and the routes call it
};

// The arguments, their combinations checked (serve_args.cc).
std::optional<int> parse_serve_args(const Args& args, ServeArgs* out);
// The config file with the command line's and the environment's overrides; the robot file
// loaded for --robot (serve_args.cc).
std::optional<int> load_serve_config(const ServeArgs& a, config::Config* cfg,
                                     std::optional<runtime::RobotBackend>* robot);
// The replay logs read and taught, or the scenario loaded (serve_backend.cc).
std::optional<int> load_serve_backend(const ServeArgs& a, const config::Config& cfg, ServeBackend* b);
// The database or the memory store; a replay's route stored in it (serve_backend.cc).
std::optional<int> open_serve_store(const ServeArgs& a, const config::Config& cfg, const ServeBackend& b,
                                    std::unique_ptr<storage::RouteStore>* store);

}  // namespace magnav::cli
