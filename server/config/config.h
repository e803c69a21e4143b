#pragma once
// The supervisor's configuration: config/magnav.json, loaded strictly (unknown key or value out
// of range: ConfigError naming the key). Every parameter carries its unit in its name.
#include <cstddef>
#include <string>
#include <vector>

#include "nav/options.h"
#include "server/config/fleet_options.h"
#include "server/config/strict_json.h"

namespace magnav::config {

struct ServerOptions {
  std::string listen_host = "127.0.0.1";
  int listen_port = 8080;
  std::string web_root = "web";                 // relative to the project root or absolute
  std::string database_path = "magnav.db";
  std::string scenario = "campus";              // name in scenarios_dir, or a file path
  std::string scenarios_dir = "config/scenarios";
  double sim_speed_factor = 1.0;                // simulated seconds per wall second
  std::string operator_token;                   // empty: generated when not on loopback
  std::vector<std::string> allowed_origins;     // besides the same host:port ("*": any)
  std::vector<std::string> allowed_hosts;       // Host names besides IP literals and localhost
  std::size_t body_limit_bytes = 1 << 20;
  std::size_t import_body_limit_bytes = 64u << 20;
  std::size_t ws_message_limit_bytes = 64u << 10;
  double read_timeout_seconds = 10.0;
  double idle_timeout_seconds = 60.0;
  double ws_state_rate_hz = 20.0;
  double ws_scan_rate_hz = 10.0;
  double ws_slow_client_close_seconds = 5.0;
  std::size_t ws_queue_limit_messages = 64;
  double teleop_deadman_seconds = 0.5;
  double teleop_max_rate_hz = 50.0;
  double obstacle_stall_alert_seconds = 30.0;   // obstacle stop this long: paused, alert; 0 never
  double control_rate_hz = 40.0;
  // A robot paced by its LIDAR (robot file lidar.paces_control_loop): a scan later than this many
  // control periods gives a cycle without it (one period while it stays late).
  double paced_timeout_periods = 1.5;
  // The control loop's nice value relative to the process: -5 puts it ahead of the HTTP and bulk
  // threads when the machine is loaded (needs CAP_SYS_NICE; /metrics magnav_loop_nice_applied).
  int control_loop_nice_increment = -5;
  // > 0: the control loop runs SCHED_FIFO at this priority while it runs at real time or slower
  // (a real robot, the live demo; as ros2_control does), so that neither the HTTP threads nor
  // other processes delay a cycle (docs/experiments.md: loop period p99 25.0 ms under the safety
  // suite's load, against 31.5 ms at nice -5). Needs CAP_SYS_NICE, else a normal thread
  // (/metrics magnav_loop_nice_applied 0). 0: a normal thread.
  int control_loop_realtime_priority = 50;
  // The method a run uses when POST /api/v1/runs names none, and the dashboard's preselection:
  // the one that did best on the hold-out suite (docs/experiments.md). A name nav::parse_method
  // accepts.
  std::string default_method = "dcs_recovery";
  // Keys below are optional in magnav.json (defaults stand when absent).
  std::size_t header_limit_bytes = 16u << 10;
  int ws_send_buffer_bytes = 64 << 10;          // SO_SNDBUF of WebSocket sockets (bounds a dead client)
  int http_threads = 2;                         // io_context threads
  int bulk_threads = 2;                         // workers of the bulk pool (imports, exports, samples)
  int bulk_nice_increment = 10;                 // nice levels the bulk workers run below the loop; 0 equal
  bool auto_teach = true;                       // teach a default route for the scenario on first start
  std::size_t max_connections = 512;            // open HTTP + WebSocket connections; more: 503
};

struct StorageOptions {
  double sample_rate_hz = 10.0;           // decimation of telemetry into run samples
  std::size_t writer_queue_capacity = 8192;
  std::size_t writer_batch_rows = 2048;
  double busy_timeout_seconds = 5.0;
  // Optional keys. Live scan recording to MCAP per run (server/api/scan_recording.h): a folder
  // ("" off, the default: about 7 kB per scan, 350 MB for a 750 m run at every scan).
  std::string scan_recording_dir;
  double scan_recording_rate_hz = 40.0;       // most scans per second of driver time recorded
  std::size_t scan_recording_queue_scans = 512;  // waiting for the writer; more are dropped, counted
};

struct Config {
  nav::NavOptions nav;
  ServerOptions server;
  StorageOptions storage;
  fleet::FleetOptions fleet;  // server/fleet/README.md; off by default
};

// Each section reader consumes its object and calls finish(); unknown keys are errors.
void read_nav_options(StrictObject obj, nav::NavOptions& out);
void read_server_options(StrictObject obj, ServerOptions& out);
void read_storage_options(StrictObject obj, StorageOptions& out);
void read_fleet_options(StrictObject obj, fleet::FleetOptions& out);

Config parse_config(const nlohmann::json& root, const std::string& source);
Config load_config_file(const std::string& path);

}  // namespace magnav::config
