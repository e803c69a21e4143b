// magnav serve: the supervisor. One port for REST (/api/v1), the WebSocket (/ws) and the
// dashboard (web/); the control loop runs the simulated robot on the chosen scenario.
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <pthread.h>
#include <random>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>
#include "nav/compass_check.h"

#include "server/storage/db_store.h"
#include "server/api/handlers.h"
#include "server/storage/memory_store.h"
#include "server/api/request_policy.h"
#include "server/api/metrics.h"
#include "server/api/scan_recording.h"
#include "server/cli/commands.h"
#include "server/cli/serve_robot.h"
#include "server/config/config.h"
#include "server/fleet/mqtt_link.h"
#include "server/http/server.h"
#include "server/drivers/replay/route_log_driver.h"
#include "server/drivers/replay/route_replay.h"
#include "server/runtime/replay_backend.h"
#include "server/runtime/runtime.h"
#include "server/runtime/sim_backend.h"

namespace magnav::cli {

namespace {

const char* kUsage =
    "usage: magnav serve [--config FILE] [--db FILE] [--listen HOST:PORT] [--scenario NAME|FILE]\n"
    "                    [--speed X] [--no-auto-teach]\n"
    "                    [--replay-teach TEACH.csv --replay-repeat REPEAT.csv [--azimuth-clockwise]]\n"
    "                    [--robot config/robots/NAME.json]\n"
    "  --config FILE     config/magnav.json by default (strict: unknown keys are errors)\n"
    "  --db FILE         SQLite database (server.database_path); \"none\": in memory only\n"
    "  --listen H:P      address to bind, 127.0.0.1:8080 by default; port 0 picks a free one\n"
    "  --scenario S      scenario name in server.scenarios_dir or a file (campus by default)\n"
    "  --speed X         simulated seconds per wall second (1 = real time)\n"
    "  --no-auto-teach   do not teach a default route when the scenario has none\n"
    "  --replay-teach F  instead of the simulator, a recorded route log (format v1): F is taught\n"
    "                    into the route 'replay-<F's name>' (a new version only when it changed)\n"
    "  --replay-repeat F the log each run plays; it moves on while the robot is commanded to move\n"
    "  --azimuth-clockwise  the logs' theta_y is clockwise: negate it (the compass check refuses\n"
    "                    a route whose azimuth turns against its heading)\n"
    "  --robot F         the real robot described by F (config/README.md): its LIDAR, magnetometer\n"
    "                    and base instead of the simulator; teaching by teleop from the dashboard\n"
    "environment: MAGNAV_OPERATOR_TOKEN sets the operator token (overrides the config)\n";

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "::1" || host == "localhost" || host.rfind("127.", 0) == 0;
}

std::string random_token() {
  std::random_device rd;
  std::string out;
  const char* hex = "0123456789abcdef";
  for (int i = 0; i < 32; ++i) out += hex[rd() % 16];
  return out;
}

}  // namespace

int run_serve(const Args& args) {
  std::string config_path = "config/magnav.json";
  std::string listen, db_path, scenario_arg;
  double speed = -1;
  bool no_auto_teach = false;
  std::string replay_teach, replay_repeat;
  bool azimuth_clockwise = false;
  std::string robot_file;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* what) -> std::string {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "magnav serve: %s needs a value\n%s", what, kUsage);
        std::exit(2);
      }
      return args[++i];
    };
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--config") {
      config_path = value("--config");
    } else if (a == "--listen") {
      listen = value("--listen");
    } else if (a == "--db") {
      db_path = value("--db");
    } else if (a == "--scenario") {
      scenario_arg = value("--scenario");
    } else if (a == "--speed") {
      const std::string v = value("--speed");
      char* end = nullptr;
      speed = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(speed > 0) || speed > 10000) {
        std::fprintf(stderr, "magnav serve: --speed must be a number in (0, 10000]\n");
        return 2;
      }
    } else if (a == "--no-auto-teach") {
      no_auto_teach = true;
    } else if (a == "--replay-teach") {
      replay_teach = value("--replay-teach");
    } else if (a == "--replay-repeat") {
      replay_repeat = value("--replay-repeat");
    } else if (a == "--robot") {
      robot_file = value("--robot");
    } else if (a == "--azimuth-clockwise") {
      azimuth_clockwise = true;
    } else {
      std::fprintf(stderr, "magnav serve: unknown argument '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  const bool replaying = !replay_teach.empty() || !replay_repeat.empty();
  if (replaying && (replay_teach.empty() || replay_repeat.empty())) {
    std::fprintf(stderr, "magnav serve: --replay-teach and --replay-repeat go together\n%s", kUsage);
    return 2;
  }
  if (replaying && !scenario_arg.empty()) {
    std::fprintf(stderr, "magnav serve: --scenario and --replay-* exclude each other\n%s", kUsage);
    return 2;
  }
  if (azimuth_clockwise && !replaying) {
    std::fprintf(stderr, "magnav serve: --azimuth-clockwise applies to --replay-* logs only\n%s", kUsage);
    return 2;
  }
  config::Config cfg;
  try {
    cfg = config::load_config_file(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return 2;
  }
  auto& so = cfg.server;
  if (!listen.empty()) {
    const auto colon = listen.rfind(':');
    if (colon == std::string::npos) {
      std::fprintf(stderr, "magnav serve: --listen wants HOST:PORT\n");
      return 2;
    }
    so.listen_host = listen.substr(0, colon);
    if (so.listen_host.size() > 2 && so.listen_host.front() == '[') so.listen_host = so.listen_host.substr(1, so.listen_host.size() - 2);
    try {
      so.listen_port = std::stoi(listen.substr(colon + 1));
    } catch (...) {
      so.listen_port = -1;
    }
    if (so.listen_port < 0 || so.listen_port > 65535) {
      std::fprintf(stderr, "magnav serve: bad port in --listen\n");
      return 2;
    }
  }
  if (!db_path.empty()) so.database_path = db_path;
  if (!scenario_arg.empty()) so.scenario = scenario_arg;
  if (speed > 0) so.sim_speed_factor = speed;
  if (no_auto_teach) so.auto_teach = false;
  std::optional<runtime::RobotBackend> robot;  // --robot: the real robot instead of a simulator
  if (!robot_file.empty()) {
    std::string why;
    if (replaying || !scenario_arg.empty()) why = "--robot excludes --scenario and --replay-*";
    else if (!(robot = robot_backend_for_serve(robot_file, cfg, &why))) why = "robot: " + why;
    if (!robot) {
      std::fprintf(stderr, "magnav serve: %s\n", why.c_str());
      return 2;
    }
    so.auto_teach = false;
  }
  if (const char* env = std::getenv("MAGNAV_OPERATOR_TOKEN"); env && *env) so.operator_token = env;
  // Host names the dashboard is reached by (DNS rebinding guard; IP literals and localhost
  // always pass): config server.allowed_hosts, plus MAGNAV_ALLOWED_HOSTS=a.example,b.example.
  if (const char* env = std::getenv("MAGNAV_ALLOWED_HOSTS"); env && *env) {
    std::string list = env;
    for (std::size_t start = 0; start <= list.size();) {
      auto comma = list.find(',', start);
      if (comma == std::string::npos) comma = list.size();
      if (comma > start) so.allowed_hosts.push_back(list.substr(start, comma - start));
      start = comma + 1;
    }
  }
  if (!api::is_ip_literal(so.listen_host)) so.allowed_hosts.push_back(so.listen_host);
  if (so.operator_token.empty() && !is_loopback(so.listen_host)) {
    so.operator_token = random_token();
    std::printf("magnav serve: bound to %s without an operator token: generated one (shown once):\n"
                "  MAGNAV_OPERATOR_TOKEN=%s\n",
                so.listen_host.c_str(), so.operator_token.c_str());
  }

  // Signals are taken by sigwait on this thread only: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // Replay: both logs are read (and the teach log taught) before anything starts, so that a bad
  // file is an error naming its line and nothing is stored.
  std::shared_ptr<const replay::RouteLog> repeat_log;
  std::optional<nav::RouteMap> replay_map;
  if (replaying) {
    auto teach = replay::load_route_log(replay_teach);
    auto repeat = replay::load_route_log(replay_repeat);
    for (const auto* r : {&teach, &repeat}) {
      if (!*r) {
        std::fprintf(stderr, "magnav serve: %s\n", r->error().c_str());
        return 2;
      }
    }
    if (azimuth_clockwise) {
      replay::flip_azimuth_sense(&teach.value());
      replay::flip_azimuth_sense(&repeat.value());
    }
    auto map = replay::teach_route_map(teach.value());
    if (!map) {
      std::fprintf(stderr, "magnav serve: %s\n", map.error().c_str());
      return 2;
    }
    if (auto why = nav::check_compass_sense(map.value(), cfg.nav.compass_check)) {
      std::fprintf(stderr, "magnav serve: %s: %s\n  (%s)\n", replay_teach.c_str(), why->c_str(),
                   azimuth_clockwise ? "it was read as clockwise (--azimuth-clockwise)"
                                     : "if the log's theta_y is clockwise, add --azimuth-clockwise");
      return 2;
    }
    replay_map = std::move(map.value());
    repeat_log = std::make_shared<const replay::RouteLog>(std::move(repeat.value()));
  }
  std::shared_ptr<const sim::Scenario> scenario;
  std::string scenario_path = sim::resolve_scenario(so.scenario, so.scenarios_dir);
  std::error_code exists_ec;
  if (replaying || robot) {
    // no simulator
  } else if (!std::filesystem::exists(scenario_path, exists_ec) && scenario_arg.empty()) {
    // The configured default is not shipped (yet): take the first usable scenario there is.
    bool found = false;
    std::string rejected;
    for (const auto& s : runtime::list_scenarios(so.scenarios_dir, cfg.nav)) {
      if (!s.usable) {
        rejected += "; " + s.name + ": " + s.problem;
        continue;
      }
      std::printf("magnav serve: scenario %s not found: using %s\n", scenario_path.c_str(), s.path.c_str());
      scenario_path = s.path;
      found = true;
      break;
    }
    if (!found) {
      std::printf("magnav serve: scenario %s not found, and %s holds no usable scenario%s\n",
                  scenario_path.c_str(), so.scenarios_dir.c_str(), rejected.c_str());
    }
  }
  try {
    if (!replaying && !robot) {
      auto loaded = sim::load_scenario_file(scenario_path);
      if (auto err = sim::check_against_nav(sim::scenario_info(*loaded), cfg.nav))
        throw sim::ScenarioError(scenario_path + ": " + *err);
      scenario = std::move(loaded);  // only a scenario that fits is served
    }
  } catch (const std::exception& e) {
    if (!scenario_arg.empty()) {
      std::fprintf(stderr, "magnav serve: scenario: %s\n", e.what());
      return 2;
    }
    std::printf("magnav serve: no usable scenario (%s): serving without a robot\n", e.what());
  }
  const std::string scenario_label =
      robot ? robot->scenario : replaying ? "replay:" + runtime::scenario_name(replay_repeat)
                : scenario ? runtime::scenario_name(scenario_path) : "none";

  std::unique_ptr<storage::RouteStore> store_owner;
  if (so.database_path.empty() || so.database_path == "none") {
    store_owner = std::make_unique<storage::MemoryStore>(cfg.storage.writer_queue_capacity);
    std::printf("magnav serve: storage in memory (routes and runs last until the server stops)\n");
  } else {
    db::DbOptions dbo;
    dbo.sample_rate_hz = cfg.storage.sample_rate_hz;
    dbo.writer_queue_capacity = cfg.storage.writer_queue_capacity;
    dbo.writer_batch_rows = cfg.storage.writer_batch_rows;
    dbo.busy_timeout_seconds = cfg.storage.busy_timeout_seconds;
    try {
      store_owner = std::make_unique<storage::DbStore>(so.database_path, dbo);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav serve: database %s: %s\n", so.database_path.c_str(), e.what());
      return 2;
    }
    std::printf("magnav serve: database %s\n", so.database_path.c_str());
  }
  storage::RouteStore& store = *store_owner;
  if (replaying) {
    // The route is stored in one transaction (a new version only when the map changed); a
    // storage error (name too long, too many nodes, a full disk) is an error, not a crash.
    const std::string name = "replay-" + runtime::scenario_name(replay_teach);
    std::int64_t id = 0;
    int version = 0;
    try {
      if (auto existing = store.find_route(name)) {
        const auto versions = store.list_versions(existing->id);
        if (!versions.empty() && versions.back().checksum == storage::route_checksum(*replay_map)) {
          id = existing->id;
          version = versions.back().version;
        }
      }
      if (version == 0) {
        const auto saved = store.save_route(name, "taught from " + replay_teach, *replay_map, {});
        id = saved.route_id;
        version = saved.version;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav serve: %s: cannot store the route '%s': %s\n", replay_teach.c_str(),
                   name.c_str(), e.what());
      return 2;
    }
    std::printf("magnav serve: replay: route '%s' (id %lld, version %d, %zu nodes, %.1f m) from %s; each run "
                "plays %s (%zu rows) while the robot is commanded to move\n",
                name.c_str(), static_cast<long long>(id), version, replay_map->size(), replay_map->length_m(),
                replay_teach.c_str(), replay_repeat.c_str(), repeat_log->rows.size());
  }

  runtime::RuntimeOptions ro;
  ro.speed_factor = robot ? 1.0 : so.sim_speed_factor;  // a real robot runs in real time
  ro.sample_rate_hz = cfg.storage.sample_rate_hz;
  ro.teleop_deadman_seconds = so.teleop_deadman_seconds;
  ro.teleop_max_rate_hz = so.teleop_max_rate_hz;
  ro.obstacle_stall_alert_seconds = so.obstacle_stall_alert_seconds;
  runtime::SteadyClock clock;
  std::unique_ptr<runtime::Runtime> rt;
  try {
    rt = std::make_unique<runtime::Runtime>(
        ro, cfg.nav, store, clock,
        robot      ? std::move(*robot)
        : replaying ? runtime::make_replay_backend(repeat_log, scenario_label, cfg.nav.wheel_base_meters)
        : scenario ? runtime::make_sim_backend(scenario, scenario_label, so.control_rate_hz)
                   : runtime::RobotBackend{});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return 2;
  }
  api::StateCache cache(cfg.nav);

  http::HttpOptions ho;
  ho.host = so.listen_host;
  ho.port = static_cast<unsigned short>(so.listen_port);
  ho.web_root = so.web_root;
  ho.body_limit_bytes = so.body_limit_bytes;
  ho.import_body_limit_bytes = so.import_body_limit_bytes;
  ho.header_limit_bytes = so.header_limit_bytes;
  ho.read_timeout_seconds = so.read_timeout_seconds;
  ho.idle_timeout_seconds = so.idle_timeout_seconds;
  ho.ws_message_limit_bytes = so.ws_message_limit_bytes;
  ho.ws_state_rate_hz = so.ws_state_rate_hz;
  ho.ws_scan_rate_hz = so.ws_scan_rate_hz;
  ho.ws_slow_client_close_seconds = so.ws_slow_client_close_seconds;
  ho.ws_queue_limit_messages = so.ws_queue_limit_messages;
  ho.ws_send_buffer_bytes = so.ws_send_buffer_bytes;
  ho.max_connections = so.max_connections;
  ho.threads = so.http_threads;
  ho.bulk_threads = so.bulk_threads;
  ho.bulk_nice_increment = so.bulk_nice_increment;

  api::Router router;
  router.set_operator_token(so.operator_token);
  router.set_policy({so.allowed_hosts, so.allowed_origins});
  http::Server* server_ptr = nullptr;
  api::ApiContext ctx;
  ctx.runtime = rt.get();
  ctx.store = &store;
  ctx.default_method = so.default_method;
  ctx.state_cache = &cache;
  ctx.scan_recording_dir = cfg.storage.scan_recording_dir;  // GET /api/v1/runs/{id}/scans.mcap
  {
    // The config in effect at start: the file with the command line's overrides (--listen,
    // --db, --scenario, --speed, --no-auto-teach) applied, so the dashboard shows what runs.
    nlohmann::json redacted = config::parse_json_file(config_path);
    if (!redacted.contains("server") || !redacted["server"].is_object()) redacted["server"] = nlohmann::json::object();
    nlohmann::json& server_json = redacted["server"];
    server_json["operator_token"] = so.operator_token.empty() ? "" : "<redacted>";
    server_json["listen_host"] = so.listen_host;
    server_json["listen_port"] = so.listen_port;  // 0: a free one, printed at start
    server_json["database_path"] = so.database_path.empty() ? "none" : so.database_path;
    server_json["scenario"] = scenario_label;  // what loaded at start (a fallback, a recording)
    server_json["sim_speed_factor"] = so.sim_speed_factor;
    server_json["auto_teach"] = so.auto_teach;
    server_json["default_method"] = so.default_method;
    if (redacted.contains("fleet") && redacted["fleet"].is_object() && redacted["fleet"].contains("password"))
      redacted["fleet"]["password"] = cfg.fleet.password.empty() ? "" : "<redacted>";
    // Command-line strings are not checked as UTF-8: replace what is not, never throw.
    ctx.config_json = redacted.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  std::unique_ptr<api::ScanRecorder> scan_recorder;  // set below when storage.scan_recording_dir is
  ctx.metrics_text = [&] {
    return api::prometheus_text(rt->metrics(), server_ptr ? server_ptr->metrics() : http::ServerMetrics{},
                                store.stored_sample_count()) +
           (scan_recorder ? api::scan_recording_metrics(scan_recorder->counters()) : std::string());
  };
  const std::string scenarios_dir = so.scenarios_dir;
  const double control_rate = so.control_rate_hz;
  const nav::NavOptions nav_options = cfg.nav;
  ctx.make_backend = [scenarios_dir, control_rate, replaying, nav_options,
                      real = !robot_file.empty()](const std::string& name) {
    if (real) throw api::ApiError(409, "serving a real robot (--robot): restart magnav serve without it to load a scenario");
    if (replaying) {
      throw api::ApiError(409, "serving a recording (--replay-*): restart magnav serve without it to load a scenario");
    }
    const std::string path = sim::resolve_scenario(name, scenarios_dir);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw api::ApiError(404, "no scenario " + name);
    try {
      auto loaded = sim::load_scenario_file(path);
      if (auto err = sim::check_against_nav(sim::scenario_info(*loaded), nav_options))
        throw sim::ScenarioError(path + ": " + *err);
      return runtime::make_sim_backend(std::move(loaded), runtime::scenario_name(path), control_rate);
    } catch (const std::exception& e) {
      throw api::ApiError(422, e.what());
    }
  };
  ctx.list_scenarios = [scenarios_dir, nav_options] { return runtime::list_scenarios(scenarios_dir, nav_options); };
  api::register_handlers(router, ctx);

  // The MQTT link (server/fleet, off by default): its hook only hands the snapshot over.
  std::unique_ptr<fleet::MqttLink> fleet_link;
  if (cfg.fleet.enabled) {
    nav::Method method = nav::Method::kDcs;
    (void)nav::parse_method(so.default_method, &method);
    try {
      fleet_link = std::make_unique<fleet::MqttLink>(cfg.fleet, *rt, method);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "magnav serve: %s\n", e.what());
      return 2;
    }
  }
  http::Server server(ho, router, *rt, cache);
  server_ptr = &server;
  rt->set_publish_hook([&server, link = fleet_link.get()](std::shared_ptr<const runtime::Snapshot> s) {
    if (link) link->offer(s);
    server.publish(std::move(s));
  });
  // Opt-in live recording of every run's scans to MCAP (storage.scan_recording_dir).
  if (!cfg.storage.scan_recording_dir.empty()) {
    api::ScanRecordingOptions sro;
    sro.dir = cfg.storage.scan_recording_dir;
    sro.rate_hz = cfg.storage.scan_recording_rate_hz;
    sro.queue_scans = cfg.storage.scan_recording_queue_scans;
    sro.lidar_forward_offset_m = cfg.nav.lidar_forward_offset_meters;
    scan_recorder = std::make_unique<api::ScanRecorder>(
        sro, [runtime_ptr = rt.get()](const std::string& what) { runtime_ptr->report_storage_failure(what); });
    rt->set_scan_tap([r = scan_recorder.get()](runtime::ScanTapItem&& item) { r->offer(std::move(item)); });
    std::printf("magnav serve: recording every run's scans to %s (at most %g per second)\n", sro.dir.c_str(),
                sro.rate_hz);
  }
  unsigned short port = 0;
  try {
    port = server.start();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: cannot listen on %s:%d: %s\n", so.listen_host.c_str(), so.listen_port, e.what());
    return 1;
  }
  rt->start();
  if (fleet_link) {
    if (cfg.fleet.dashboard_url.empty())
      fleet_link->set_dashboard_url("http://" + so.listen_host + ":" + std::to_string(port) + "/");
    fleet_link->start();
    const auto b = fleet::broker_address(cfg.fleet);
    std::printf("magnav serve: fleet: MQTT link to %s:%d%s as %s\n", b.host.c_str(), b.port, b.tls ? " (TLS)" : "",
                fleet_link->topics().base.c_str());
  }
  std::printf("magnav serve: scenario %s, speed x%g, dashboard at http://%s:%u/\n", scenario_label.c_str(),
              so.sim_speed_factor, so.listen_host.c_str(), port);
  std::printf("magnav serve: operator token %s\n", so.operator_token.empty() ? "not required (loopback)" : "required for every change");
  std::fflush(stdout);

  std::thread teacher;
  if (scenario && so.auto_teach && !store.find_route(scenario_label)) {
    std::printf("magnav serve: no route for scenario '%s': teaching one in the background (the simulated "
                "operator drives the desired path, headless); runs can start when it is stored\n",
                scenario_label.c_str());
    std::fflush(stdout);
    teacher = std::thread([&store, scenario, scenario_label, nav = cfg.nav] {
      auto result = sim::run_teach(scenario, nav, 1);
      if (!result.error.empty()) {
        std::printf("magnav serve: auto-teach failed: %s\n", result.error.c_str());
      } else if (auto err = nav::check_route(result.map, nav.compass_check)) {
        std::printf("magnav serve: auto-taught route unusable: %s\n", err->c_str());
      } else {
        try {
          const auto saved = store.save_route(scenario_label, "auto-taught at first start", result.map,
                                              result.true_trajectory);
          std::printf("magnav serve: auto-taught route '%s' (id %lld, version %d): %zu nodes, %.1f m\n",
                      scenario_label.c_str(), static_cast<long long>(saved.route_id), saved.version,
                      result.map.size(), result.map.length_m());
        } catch (const std::exception& e) {
          std::printf("magnav serve: auto-taught route not stored: %s\n", e.what());
        }
      }
      std::fflush(stdout);
    });
  }

  int sig = 0;
  sigwait(&signals, &sig);
  std::printf("magnav serve: %s: stopping the robot, closing the run, flushing storage\n",
              sig == SIGINT ? "SIGINT" : "SIGTERM");
  std::fflush(stdout);
  rt->shutdown();
  if (scan_recorder) scan_recorder->drain();  // the interrupted run's file completed
  scan_recorder.reset();
  if (fleet_link) fleet_link->stop();  // after the robot's last state: OFFLINE, no last will
  server.stop();
  if (teacher.joinable()) teacher.join();
  std::printf("magnav serve: stopped\n");
  return 0;
}

}  // namespace magnav::cli
