#include "server/config/config.h"

#include "nav/telemetry.h"

namespace magnav::config {

void read_server_options(StrictObject o, ServerOptions& s) {
  o.string("listen_host", s.listen_host);
  o.integer("listen_port", s.listen_port, 0, 65535);
  o.string("web_root", s.web_root);
  o.string("database_path", s.database_path);
  o.string("scenario", s.scenario);
  o.string("scenarios_dir", s.scenarios_dir);
  o.number("sim_speed_factor", s.sim_speed_factor, 0.01, 10000.0);
  o.string("operator_token", s.operator_token);
  o.strings("allowed_origins", s.allowed_origins);
  o.strings("allowed_hosts", s.allowed_hosts);
  o.size("body_limit_bytes", s.body_limit_bytes, 1024, 1u << 30);
  o.size("import_body_limit_bytes", s.import_body_limit_bytes, 1024, 1u << 31);
  o.size("ws_message_limit_bytes", s.ws_message_limit_bytes, 256, 1u << 24);
  o.number("read_timeout_seconds", s.read_timeout_seconds, 0.1, 3600.0);
  o.number("idle_timeout_seconds", s.idle_timeout_seconds, 0.1, 86400.0);
  o.number("ws_state_rate_hz", s.ws_state_rate_hz, 0.1, 100.0);
  o.number("ws_scan_rate_hz", s.ws_scan_rate_hz, 0.1, 40.0);
  o.number("ws_slow_client_close_seconds", s.ws_slow_client_close_seconds, 0.1, 600.0);
  o.size("ws_queue_limit_messages", s.ws_queue_limit_messages, 2, 100000);
  o.number("teleop_deadman_seconds", s.teleop_deadman_seconds, 0.05, 10.0);
  o.number("teleop_max_rate_hz", s.teleop_max_rate_hz, 1.0, 1000.0);
  o.number("obstacle_stall_alert_seconds", s.obstacle_stall_alert_seconds, 0.0, 86400.0);
  o.number("control_rate_hz", s.control_rate_hz, 1.0, 1000.0);
  o.number("paced_timeout_periods", s.paced_timeout_periods, 1.0, 10.0);
  o.integer("control_loop_nice_increment", s.control_loop_nice_increment, -20, 19);
  o.integer("control_loop_realtime_priority", s.control_loop_realtime_priority, 0, 99);
  o.string("default_method", s.default_method);
  if (nav::Method m; !nav::parse_method(s.default_method, &m)) {
    o.fail("default_method", "must be dcs, odometry, geometric, magnetic, mnpc, dcs_hysteresis or dcs_recovery");
  }
  o.size("header_limit_bytes", s.header_limit_bytes, 1024, 1u << 20);
  o.integer("ws_send_buffer_bytes", s.ws_send_buffer_bytes, 0, 64 << 20);
  o.integer("http_threads", s.http_threads, 1, 64);
  o.integer("bulk_threads", s.bulk_threads, 1, 64);
  o.integer("bulk_nice_increment", s.bulk_nice_increment, 0, 19);
  o.boolean("auto_teach", s.auto_teach);
  o.size("max_connections", s.max_connections, 4, 1u << 20);
  o.finish();
}

void read_storage_options(StrictObject o, StorageOptions& s) {
  o.number("sample_rate_hz", s.sample_rate_hz, 0.1, 1000.0);
  o.size("writer_queue_capacity", s.writer_queue_capacity, 16, 1u << 24);
  o.size("writer_batch_rows", s.writer_batch_rows, 1, 1u << 20);
  o.number("busy_timeout_seconds", s.busy_timeout_seconds, 0.0, 600.0);
  o.string("scan_recording_dir", s.scan_recording_dir);
  o.number("scan_recording_rate_hz", s.scan_recording_rate_hz, 0.1, 1000.0);
  o.size("scan_recording_queue_scans", s.scan_recording_queue_scans, 1, 1u << 20);
  o.finish();
}

void read_fleet_options(StrictObject o, fleet::FleetOptions& f) {
  o.boolean("enabled", f.enabled);
  o.string("broker_url", f.broker_url);
  o.string("broker_host", f.broker_host);
  o.integer("broker_port", f.broker_port, 1, 65535);
  o.string("client_id", f.client_id);
  o.string("username", f.username);
  o.string("password", f.password);
  o.string("tls_ca_file", f.tls_ca_file);
  o.string("tls_cert_file", f.tls_cert_file);
  o.string("tls_key_file", f.tls_key_file);
  o.string("topic_prefix", f.topic_prefix);
  o.string("interface_version", f.interface_version);
  o.string("manufacturer", f.manufacturer);
  o.string("serial_number", f.serial_number);
  o.string("dashboard_url", f.dashboard_url);
  o.number("state_period_seconds", f.state_period_seconds, 0.05, 60.0);
  o.number("visualization_period_seconds", f.visualization_period_seconds, 0.02, 60.0);
  o.integer("keepalive_seconds", f.keepalive_seconds, 5, 3600);  // libmosquitto: >= 5
  o.integer("reconnect_min_seconds", f.reconnect_min_seconds, 1, 3600);
  o.integer("reconnect_max_seconds", f.reconnect_max_seconds, 1, 3600);
  o.integer("event_queue_limit_messages", f.event_queue_limit_messages, 1, 1000000);
  o.finish();
}

Config parse_config(const nlohmann::json& root, const std::string& source) {
  Config c;
  StrictObject o(root, "", source);
  read_nav_options(o.child("nav"), c.nav);
  read_server_options(o.child("server"), c.server);
  read_storage_options(o.child("storage"), c.storage);
  read_fleet_options(o.child("fleet"), c.fleet);
  o.finish();
  return c;
}

Config load_config_file(const std::string& path) { return parse_config(parse_json_file(path), path); }

}  // namespace magnav::config
