#pragma once
// MagNav's MQTT payloads (server/PROTOCOL.md "Fleet (MQTT)", protocol "magnav-fleet/1") in the
// VDA 5050 topic layout, as pure functions: JSON text <-> plain structs, no sockets, no clocks
// (time is an argument). The link (mqtt_link.*) moves the bytes; this file decides what they say.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nav/telemetry.h"
#include "server/config/fleet_options.h"
#include "server/drivers/robot_driver.h"
#include "server/runtime/runtime.h"

namespace magnav::fleet {

inline constexpr const char* kProtocol = "magnav-fleet/1";
inline constexpr const char* kVdaVersion = "2.0.0";  // the VDA 5050 header's `version`

// <prefix>/<version>/<manufacturer>/<serial>/<topic>.
struct Topics {
  std::string base;
  std::string connection, state, visualization, order, instant_actions, events, runs;
  // MagNav's stop-only door: instant actions of anyone authorised, of which only `estop` is obeyed.
  std::string instant_actions_estop;
};
Topics make_topics(const FleetOptions& o);
// Why the options cannot make topics or a client (a level with '/', '+', '#', empty...), or nullopt.
std::optional<std::string> check_options(const FleetOptions& o);

// Broker address from fleet.broker_url (mqtt:// or mqtts://) or broker_host/broker_port.
struct BrokerAddress {
  std::string host;
  int port = 1883;
  bool tls = false;
};
// Throws std::invalid_argument naming what is wrong.
BrokerAddress broker_address(const FleetOptions& o);

struct Header {
  std::uint64_t header_id = 0;  // per topic, +1 per message
  double unix_s = 0;            // timestamp (ISO 8601 UTC, ms)
  std::string manufacturer, serial_number;
};
std::string iso8601_ms(double unix_s);

// `connection`: ONLINE (retained, on connect), OFFLINE (retained, on a clean shutdown),
// CONNECTIONBROKEN (the last will the broker publishes when the link dies).
std::string connection_json(const Header& h, std::string_view connection_state);

// ---- Instant actions and orders (subscribed) ----
enum class Door { kOperator, kStopOnly };  // the topic a message arrived on (the broker's ACL decides who may write it)
enum class ActionType { kEstop, kReleaseEstop, kStartPause, kStopPause, kCancelOrder, kStateRequest };
std::string_view to_string(ActionType t);
std::optional<ActionType> parse_action_type(std::string_view s);

struct Action {
  std::string id;
  ActionType type = ActionType::kEstop;
  runtime::Mission release_to = runtime::Mission::kIdle;  // releaseEstop's parameter `to`
};
// VDA 5050 actionStatus: WAITING, INITIALIZING, RUNNING, PAUSED, FINISHED, FAILED.
struct ActionState {
  std::string id, type, status, description;
};
struct ParsedActions {
  std::vector<Action> accepted;       // to run, in order (an estop first)
  std::vector<ActionState> refused;   // answered FAILED at once
};
// The stop-only door e-stops whatever the payload says (like REST's e-stop): a message there that
// cannot be read is still one estop (id "unreadable"); any other action type there is refused.
// At the operator door a message that is not an instantActions object is refused as a whole.
ParsedActions parse_instant_actions(std::string_view payload, Door door);

struct Order {
  std::string order_id;
  std::int64_t order_update_id = 0;
  runtime::RunRequest run;
};
// The same rules as POST /api/v1/runs (route_id >= 1, version 0..1e6, speed_mps 0.05..2, day
// 0..1000, a known method). The error names the field.
struct OrderResult {
  std::optional<Order> order;
  std::string error;
  std::string order_id;  // when readable: for the FAILED answer
};
OrderResult parse_order(std::string_view payload, nav::Method default_method);

// ---- State, visualization, events, run summaries (published) ----
struct ErrorItem {
  std::string type, level, description;  // VDA errorType / errorLevel (WARNING, FATAL) / errorDescription
};
struct StateView {
  double t_s = 0;
  std::string mission;
  bool driving = false;     // repeating or teaching and commanded to move
  bool estopped = false;
  bool paused = false;
  std::optional<runtime::RouteRef> route;
  std::optional<runtime::RunRef> run;
  std::string order_id;
  std::int64_t order_update_id = 0;
  bool has_telemetry = false;
  double d_m = nav::kNaN, confidence = nav::kNaN;
  std::string winner;       // navigator driving, empty: none
  std::string stop_reason;  // nav::StopReason
  bool position_initialized = false;
  nav::Pose2 pose;
  double v_mps = 0, omega_radps = 0;
  std::optional<drivers::BatteryState> battery;  // a real base's report (snapshot.devices); never in simulation
  std::string dashboard_url;
  std::vector<ActionState> action_states;
  std::vector<ErrorItem> errors;
};
StateView state_view(const runtime::Snapshot& s);
std::vector<ErrorItem> error_items(const std::vector<runtime::Event>& active_events);
std::string state_json(const Header& h, const StateView& v);
std::string visualization_json(const Header& h, const StateView& v);
std::string event_json(const Header& h, const runtime::Event& e);
// A run's end: the outcome of a run_* end event ("done", "stopped", ...), or nullopt.
std::optional<std::string> run_end_outcome(const runtime::Event& e);
// The run's summary: the run and route as the link saw them last, the statistics the snapshot
// that carried the end event holds.
std::string run_summary_json(const Header& h, const runtime::RunRef& run,
                             const std::optional<runtime::RouteRef>& route, const storage::RunStats& stats,
                             const std::string& outcome);

}  // namespace magnav::fleet
