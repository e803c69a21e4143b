#include "server/api/metrics.h"

#include <cstdio>

namespace magnav::api {

namespace {
void metric(std::string& out, const char* name, const char* type, const char* help, double value) {
  char line[256];
  std::snprintf(line, sizeof line, "# HELP %s %s\n# TYPE %s %s\n%s %.9g\n", name, help, name, type, name, value);
  out += line;
}
}  // namespace

std::string prometheus_text(const runtime::RuntimeMetrics& r, const ServerMetrics& s,
                            std::uint64_t stored_samples) {
  std::string o;
  o.reserve(4096);
  metric(o, "magnav_loop_cycles_total", "counter", "control-loop cycles", static_cast<double>(r.cycles));
  metric(o, "magnav_loop_overruns_total", "counter", "cycles that took longer than their period", static_cast<double>(r.overruns));
  metric(o, "magnav_loop_target_period_seconds", "gauge", "driver period divided by the speed factor", r.target_period_s);
  o += "# HELP magnav_loop_period_seconds wall time between cycle starts (last 4096 cycles)\n"
       "# TYPE magnav_loop_period_seconds summary\n";
  char line[256];
  std::snprintf(line, sizeof line, "magnav_loop_period_seconds{quantile=\"0.5\"} %.9g\nmagnav_loop_period_seconds{quantile=\"0.99\"} %.9g\nmagnav_loop_period_seconds{quantile=\"1\"} %.9g\n",
                r.period_p50_s, r.period_p99_s, r.period_max_s);
  o += line;
  o += "# HELP magnav_estop_applied_seconds e-stop request to the loop having stopped the robot (last 256)\n"
       "# TYPE magnav_estop_applied_seconds summary\n";
  std::snprintf(line, sizeof line, "magnav_estop_applied_seconds{quantile=\"0.5\"} %.9g\nmagnav_estop_applied_seconds{quantile=\"0.99\"} %.9g\nmagnav_estop_applied_seconds{quantile=\"1\"} %.9g\n",
                r.estop_applied_p50_s, r.estop_applied_p99_s, r.estop_applied_max_s);
  o += line;
  o += "# HELP magnav_estop_acknowledged_seconds e-stop request to its latch written, crash-safe (last 256)\n"
       "# TYPE magnav_estop_acknowledged_seconds summary\n";
  std::snprintf(line, sizeof line, "magnav_estop_acknowledged_seconds{quantile=\"0.5\"} %.9g\nmagnav_estop_acknowledged_seconds{quantile=\"0.99\"} %.9g\nmagnav_estop_acknowledged_seconds{quantile=\"1\"} %.9g\n",
                r.estop_acknowledged_p50_s, r.estop_acknowledged_p99_s, r.estop_acknowledged_max_s);
  o += line;
  metric(o, "magnav_estops_total", "counter", "e-stops acknowledged", static_cast<double>(r.estops));
  metric(o, "magnav_loop_nice_applied", "gauge", "1 when server.control_loop_nice_increment took effect", r.loop_nice_applied ? 1.0 : 0.0);
  metric(o, "magnav_loop_busy_p99_seconds", "gauge", "p99 wall time spent inside one cycle", r.busy_p99_s);
  metric(o, "magnav_command_queue_depth", "gauge", "commands waiting for the loop", static_cast<double>(r.command_queue_depth));
  metric(o, "magnav_writer_queue_depth", "gauge", "items waiting for the db writer", static_cast<double>(r.writer_queue_depth));
  metric(o, "magnav_samples_enqueued_total", "counter", "run samples handed to the writer", static_cast<double>(r.samples_enqueued));
  metric(o, "magnav_samples_dropped_total", "counter", "run samples dropped: writer queue full", static_cast<double>(r.samples_dropped));
  metric(o, "magnav_stored_samples", "gauge", "run samples in storage", static_cast<double>(stored_samples));
  metric(o, "magnav_publications_total", "counter", "telemetry publications of the loop", static_cast<double>(r.publications));
  metric(o, "magnav_http_requests_total", "counter", "HTTP responses sent", static_cast<double>(s.http_requests));
  metric(o, "magnav_http_client_errors_total", "counter", "4xx responses", static_cast<double>(s.http_4xx));
  metric(o, "magnav_http_server_errors_total", "counter", "5xx responses", static_cast<double>(s.http_5xx));
  metric(o, "magnav_ws_clients", "gauge", "connected WebSocket clients", static_cast<double>(s.ws_clients));
  metric(o, "magnav_ws_connections_total", "counter", "WebSocket connections accepted", static_cast<double>(s.ws_connections_total));
  metric(o, "magnav_ws_messages_sent_total", "counter", "WebSocket messages written", static_cast<double>(s.ws_messages_sent));
  metric(o, "magnav_ws_states_replaced_total", "counter", "states dropped: a newer one replaced them in a client queue", static_cast<double>(s.ws_states_replaced));
  metric(o, "magnav_ws_scans_replaced_total", "counter", "scans dropped: a newer one replaced them in a client queue", static_cast<double>(s.ws_scans_replaced));
  metric(o, "magnav_ws_slow_closed_total", "counter", "clients closed for staying behind", static_cast<double>(s.ws_slow_closed));
  metric(o, "magnav_ws_rejected_total", "counter", "WebSocket upgrades refused (origin, path)", static_cast<double>(s.ws_rejected));
  metric(o, "magnav_ws_commands_total", "counter", "WebSocket commands received", static_cast<double>(s.ws_commands));
  metric(o, "magnav_ws_queue_max", "gauge", "deepest per-client event queue seen", static_cast<double>(s.ws_queue_max));
  return o;
}

}  // namespace magnav::api
