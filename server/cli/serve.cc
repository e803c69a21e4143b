// magnav serve: the supervisor. One port for REST (/api/v1), the WebSocket (/ws) and the
// dashboard (web/); the control loop runs the simulated robot on the chosen scenario.
// run_serve calls the phases in turn: parse, overrides (serve_args.cc), backend, store
// (serve_backend.cc), serve (here).
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <pthread.h>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "nav/compass_check.h"
#include "server/api/handlers.h"
#include "server/api/metrics.h"
#include "server/api/scan_recording.h"
#include "server/cli/commands.h"
#include "server/cli/serve_phases.h"
#include "server/fleet/mqtt_link.h"
#include "server/http/server.h"
#include "server/runtime/replay_backend.h"
#include "server/runtime/runtime.h"
#include "server/runtime/sim_backend.h"

namespace magnav::cli {

namespace {

runtime::RuntimeOptions runtime_options(const config::Config& cfg, bool real_robot) {
  const auto& so = cfg.server;
  runtime::RuntimeOptions ro;
  ro.speed_factor = real_robot ? 1.0 : so.sim_speed_factor;  // a real robot runs in real time
  ro.sample_rate_hz = cfg.storage.sample_rate_hz;
  ro.teleop_deadman_seconds = so.teleop_deadman_seconds;
  ro.teleop_max_rate_hz = so.teleop_max_rate_hz;
  ro.obstacle_stall_alert_seconds = so.obstacle_stall_alert_seconds;
  ro.paced_timeout_periods = so.paced_timeout_periods;
  ro.loop_nice_increment = so.control_loop_nice_increment;
  ro.loop_realtime_priority = so.control_loop_realtime_priority;
  return ro;
}

// The runtime on the backend (the real robot moved out of b), or nullptr having printed why.
std::unique_ptr<runtime::Runtime> make_runtime(const config::Config& cfg, ServeBackend& b, storage::RouteStore& store,
                                               runtime::Clock& clock) {
  const bool real = b.robot.has_value();
  try {
    return std::make_unique<runtime::Runtime>(
        runtime_options(cfg, real), cfg.nav, store, clock,
        real         ? std::move(*b.robot)
        : b.repeat_log ? runtime::make_replay_backend(b.repeat_log, b.scenario_label, cfg.nav.wheel_base_meters)
        : b.scenario ? runtime::make_sim_backend(b.scenario, b.scenario_label, cfg.server.control_rate_hz)
                     : runtime::RobotBackend{});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return nullptr;
  }
}

http::HttpOptions http_options(const config::ServerOptions& so) {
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
  return ho;
}

// The config in effect at start: the file with the command line's overrides (--listen, --db,
// --scenario, --speed, --no-auto-teach) applied, so the dashboard shows what runs.
std::string config_in_effect(const std::string& config_path, const config::Config& cfg,
                             const std::string& scenario_label) {
  const auto& so = cfg.server;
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
  return redacted.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// The backend a scenario name loads (POST /api/v1/scenario); none while serving a real robot
// or a recording.
std::function<runtime::RobotBackend(const std::string&)> backend_factory(const config::Config& cfg, bool replaying,
                                                                       bool real) {
  const std::string scenarios_dir = cfg.server.scenarios_dir;
  const double control_rate = cfg.server.control_rate_hz;
  const nav::NavOptions nav_options = cfg.nav;
  return [scenarios_dir, control_rate, replaying, nav_options,
                      real](const std::string& name) {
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
}

// Opt-in live recording of every run's scans to MCAP (storage.scan_recording_dir).
std::unique_ptr<api::ScanRecorder> start_scan_recording(const config::Config& cfg, runtime::Runtime* rt) {
  if (cfg.storage.scan_recording_dir.empty()) return nullptr;
  api::ScanRecordingOptions sro;
  sro.dir = cfg.storage.scan_recording_dir;
  sro.rate_hz = cfg.storage.scan_recording_rate_hz;
  sro.queue_scans = cfg.storage.scan_recording_queue_scans;
  sro.lidar_forward_offset_m = cfg.nav.lidar_forward_offset_meters;
  runtime::Runtime* runtime_ptr = rt;
  auto scan_recorder = std::make_unique<api::ScanRecorder>(
      sro, [runtime_ptr](const std::string& what) { runtime_ptr->report_storage_failure(what); });
  rt->set_scan_tap([r = scan_recorder.get()](runtime::ScanTapItem&& item) { r->offer(std::move(item)); });
  std::printf("magnav serve: recording every run's scans to %s (at most %g per second)\n", sro.dir.c_str(),
              sro.rate_hz);
  return scan_recorder;
}

// Teaches a route for the scenario in the background when it has none (auto_teach).
std::thread start_auto_teach(const config::Config& cfg, const ServeBackend& b, storage::RouteStore& store) {
  const std::string& scenario_label = b.scenario_label;
  const std::shared_ptr<const sim::Scenario> scenario = b.scenario;
  if (!(scenario && cfg.server.auto_teach && !store.find_route(scenario_label))) return {};
  std::printf("magnav serve: no route for scenario '%s': teaching one in the background (the simulated "
              "operator drives the desired path, headless); runs can start when it is stored\n",
              scenario_label.c_str());
  std::fflush(stdout);
  return std::thread([&store, scenario, scenario_label, nav = cfg.nav] {
    auto result = sim::run_teach(scenario, nav, 1);
    if (!result.error.empty()) {
      std::printf("magnav serve: auto-teach failed: %s\n", result.error.c_str());
    } else if (auto err = nav::check_route(result.map, nav.compass_check)) {
      std::printf("magnav serve: auto-taught route unusable: %s\n", err->c_str());
    } else {
      try {
        const auto saved = store.save_route(scenario_label, "auto-taught at first start", result.map,
                                            result.true_trajectory, {scenario_label});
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

// The MQTT link when cfg.fleet is enabled (else none); false when it cannot be made (printed).
bool make_fleet_link(const config::Config& cfg, runtime::Runtime& rt, std::unique_ptr<fleet::MqttLink>* out) {
  if (!cfg.fleet.enabled) return true;
  nav::Method method = nav::Method::kDcs;
  (void)nav::parse_method(cfg.server.default_method, &method);
  try {
    *out = std::make_unique<fleet::MqttLink>(cfg.fleet, rt, method);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: %s\n", e.what());
    return false;
  }
  return true;
}

void start_fleet_link(const config::Config& cfg, unsigned short port, fleet::MqttLink* link) {
  const auto& so = cfg.server;
  if (cfg.fleet.dashboard_url.empty())
    link->set_dashboard_url("http://" + so.listen_host + ":" + std::to_string(port) + "/");
  link->start();
  const auto b = fleet::broker_address(cfg.fleet);
  std::printf("magnav serve: fleet: MQTT link to %s:%d%s as %s\n", b.host.c_str(), b.port, b.tls ? " (TLS)" : "",
              link->topics().base.c_str());
}

// The serve phase: the runtime, the API, the HTTP server, the fleet link and the scan recorder
// started; then until SIGINT or SIGTERM; then everything stopped in order.
int serve(const ServeArgs& a, config::Config& cfg, ServeBackend& b, storage::RouteStore& store,
          const sigset_t& signals) {
  auto& so = cfg.server;
  runtime::SteadyClock clock;
  std::unique_ptr<runtime::Runtime> rt = make_runtime(cfg, b, store, clock);
  if (!rt) return 2;
  api::StateCache cache(cfg.nav);
  const http::HttpOptions ho = http_options(so);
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
  ctx.config_json = config_in_effect(a.config_path, cfg, b.scenario_label);
  std::unique_ptr<api::ScanRecorder> scan_recorder;  // set below when storage.scan_recording_dir is
  ctx.metrics_text = [&] {
    return api::prometheus_text(rt->metrics(), server_ptr ? server_ptr->metrics() : http::ServerMetrics{},
                                store.stored_sample_count()) +
           (scan_recorder ? api::scan_recording_metrics(scan_recorder->counters()) : std::string());
  };
  ctx.make_backend = backend_factory(cfg, a.replaying(), !a.robot_file.empty());
  ctx.list_scenarios = [scenarios_dir = so.scenarios_dir, nav_options = cfg.nav] {
    return runtime::list_scenarios(scenarios_dir, nav_options);
  };
  api::register_handlers(router, ctx);

  // The MQTT link (server/fleet, off by default): its hook only hands the snapshot over.
  std::unique_ptr<fleet::MqttLink> fleet_link;
  if (!make_fleet_link(cfg, *rt, &fleet_link)) return 2;
  http::Server server(ho, router, *rt, cache);
  server_ptr = &server;
  rt->set_publish_hook([&server, link = fleet_link.get()](std::shared_ptr<const runtime::Snapshot> s) {
    if (link) link->offer(s);
    server.publish(std::move(s));
  });
  scan_recorder = start_scan_recording(cfg, rt.get());
  unsigned short port = 0;
  try {
    port = server.start();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magnav serve: cannot listen on %s:%d: %s\n", so.listen_host.c_str(), so.listen_port, e.what());
    return 1;
  }
  rt->start();
  if (fleet_link) start_fleet_link(cfg, port, fleet_link.get());
  std::printf("magnav serve: scenario %s, speed x%g, dashboard at http://%s:%u/\n", b.scenario_label.c_str(),
              so.sim_speed_factor, so.listen_host.c_str(), port);
  std::printf("magnav serve: operator token %s\n", so.operator_token.empty() ? "not required (loopback)" : "required for every change");
  std::fflush(stdout);

  std::thread teacher = start_auto_teach(cfg, b, store);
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

}  // namespace

int run_serve(const Args& args) {
  ServeArgs a;
  if (auto rc = parse_serve_args(args, &a)) return *rc;
  config::Config cfg;
  ServeBackend b;
  if (auto rc = load_serve_config(a, &cfg, &b.robot)) return *rc;
  // Signals are taken by sigwait on this thread only: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  if (auto rc = load_serve_backend(a, cfg, &b)) return *rc;
  std::unique_ptr<storage::RouteStore> store;
  if (auto rc = open_serve_store(a, cfg, b, &store)) return *rc;
  return serve(a, cfg, b, *store, signals);
}

}  // namespace magnav::cli
