// magnav serve, phases backend and store: the replay logs read and taught or the scenario
// loaded; the database or the memory store, a replay's route stored in it.
#include <cstdio>
#include <filesystem>
#include <string>

#include "nav/compass_check.h"
#include "server/cli/serve_phases.h"
#include "server/drivers/replay/route_log_driver.h"
#include "server/drivers/replay/route_replay.h"
#include "server/runtime/sim_backend.h"
#include "server/storage/db_store.h"
#include "server/storage/memory_store.h"

namespace magnav::cli {
namespace {

// Replay: both logs are read (and the teach log taught) before anything starts, so that a bad
// file is an error naming its line and nothing is stored.
std::optional<int> load_replay(const ServeArgs& a, const config::Config& cfg, ServeBackend* b) {
  auto teach = replay::load_route_log(a.replay_teach);
  auto repeat = replay::load_route_log(a.replay_repeat);
  for (const auto* r : {&teach, &repeat}) {
    if (!*r) {
      std::fprintf(stderr, "magnav serve: %s\n", r->error().c_str());
      return 2;
    }
  }
  if (a.azimuth_clockwise) {
    replay::flip_azimuth_sense(&teach.value());
    replay::flip_azimuth_sense(&repeat.value());
  }
  auto map = replay::teach_route_map(teach.value());
  if (!map) {
    std::fprintf(stderr, "magnav serve: %s\n", map.error().c_str());
    return 2;
  }
  if (auto why = nav::check_compass_sense(map.value(), cfg.nav.compass_check)) {
    std::fprintf(stderr, "magnav serve: %s: %s\n  (%s)\n", a.replay_teach.c_str(), why->c_str(),
                 a.azimuth_clockwise ? "it was read as clockwise (--azimuth-clockwise)"
                                   : "if the log's theta_y is clockwise, add --azimuth-clockwise");
    return 2;
  }
  b->replay_map = std::move(map.value());
  b->repeat_log = std::make_shared<const replay::RouteLog>(std::move(repeat.value()));
  return std::nullopt;
}

}  // namespace

std::optional<int> load_serve_backend(const ServeArgs& a, const config::Config& cfg, ServeBackend* b) {
  const auto& so = cfg.server;
  if (a.replaying()) {
    if (auto rc = load_replay(a, cfg, b)) return rc;
  }
  b->scenario_path = sim::resolve_scenario(so.scenario, so.scenarios_dir);
  std::error_code exists_ec;
  if (a.replaying() || b->robot) {
    // no simulator
  } else if (!std::filesystem::exists(b->scenario_path, exists_ec) && a.scenario_arg.empty()) {
    // The configured default is not shipped (yet): take the first usable scenario there is.
    bool found = false;
    std::string rejected;
    for (const auto& s : runtime::list_scenarios(so.scenarios_dir, cfg.nav)) {
      if (!s.usable) {
        rejected += "; " + s.name + ": " + s.problem;
        continue;
      }
      std::printf("magnav serve: scenario %s not found: using %s\n", b->scenario_path.c_str(), s.path.c_str());
      b->scenario_path = s.path;
      found = true;
      break;
    }
    if (!found) {
      std::printf("magnav serve: scenario %s not found, and %s holds no usable scenario%s\n",
                  b->scenario_path.c_str(), so.scenarios_dir.c_str(), rejected.c_str());
    }
  }
  try {
    if (!a.replaying() && !b->robot) {
      auto loaded = sim::load_scenario_file(b->scenario_path);
      if (auto err = sim::check_against_nav(sim::scenario_info(*loaded), cfg.nav))
        throw sim::ScenarioError(b->scenario_path + ": " + *err);
      b->scenario = std::move(loaded);  // only a scenario that fits is served
    }
  } catch (const std::exception& e) {
    if (!a.scenario_arg.empty()) {
      std::fprintf(stderr, "magnav serve: scenario: %s\n", e.what());
      return 2;
    }
    std::printf("magnav serve: no usable scenario (%s): serving without a robot\n", e.what());
  }
  b->scenario_label =
      b->robot ? b->robot->scenario : a.replaying() ? "replay:" + runtime::scenario_name(a.replay_repeat)
                : b->scenario ? runtime::scenario_name(b->scenario_path) : "none";
  return std::nullopt;
}

std::optional<int> open_serve_store(const ServeArgs& a, const config::Config& cfg, const ServeBackend& b,
                                    std::unique_ptr<storage::RouteStore>* store) {
  const auto& so = cfg.server;
  if (so.database_path.empty() || so.database_path == "none") {
    *store = std::make_unique<storage::MemoryStore>(cfg.storage.writer_queue_capacity);
    std::printf("magnav serve: storage in memory (routes and runs last until the server stops)\n");
  } else {
    db::DbOptions dbo;
    dbo.sample_rate_hz = cfg.storage.sample_rate_hz;
    dbo.writer_queue_capacity = cfg.storage.writer_queue_capacity;
    dbo.writer_batch_rows = cfg.storage.writer_batch_rows;
    dbo.busy_timeout_seconds = cfg.storage.busy_timeout_seconds;
    try {
      *store = std::make_unique<storage::DbStore>(so.database_path, dbo, /*mark_session=*/true);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav serve: database %s: %s\n", so.database_path.c_str(), e.what());
      return 2;
    }
    std::printf("magnav serve: database %s\n", so.database_path.c_str());
  }
  if (a.replaying()) {
    // The route is stored in one transaction (a new version only when the map changed); a
    // storage error (name too long, too many nodes, a full disk) is an error, not a crash.
    const std::string name = "replay-" + runtime::scenario_name(a.replay_teach);
    std::int64_t id = 0;
    int version = 0;
    try {
      if (auto existing = (*store)->find_route(name)) {
        const auto versions = (*store)->list_versions(existing->id);
        if (!versions.empty() && versions.back().checksum == storage::route_checksum(*b.replay_map)) {
          id = existing->id;
          version = versions.back().version;
        }
      }
      if (version == 0) {
        const auto saved = (*store)->save_route(name, "taught from " + a.replay_teach, *b.replay_map, {},
                                                {b.scenario_label});
        id = saved.route_id;
        version = saved.version;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav serve: %s: cannot store the route '%s': %s\n", a.replay_teach.c_str(),
                   name.c_str(), e.what());
      return 2;
    }
    std::printf("magnav serve: replay: route '%s' (id %lld, version %d, %zu nodes, %.1f m) from %s; each run "
                "plays %s (%zu rows) while the robot is commanded to move\n",
                name.c_str(), static_cast<long long>(id), version, b.replay_map->size(), b.replay_map->length_m(),
                a.replay_teach.c_str(), a.replay_repeat.c_str(), b.repeat_log->rows.size());
  }
  return std::nullopt;
}

}  // namespace magnav::cli
