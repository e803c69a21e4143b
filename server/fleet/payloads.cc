#include "server/fleet/payloads.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace magnav::fleet {

using nlohmann::json;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json header_json(const Header& h) {
  return {{"headerId", h.header_id},
          {"timestamp", iso8601_ms(h.unix_s)},
          {"version", kVdaVersion},
          {"manufacturer", h.manufacturer},
          {"serialNumber", h.serial_number},
          {"protocol", kProtocol}};
}

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

std::optional<std::string> check_level(const char* key, const std::string& v) {
  if (v.empty()) return std::string("fleet.") + key + ": must not be empty";
  for (char c : v) {
    if (c == '/' || c == '+' || c == '#' || c == '\0' || static_cast<unsigned char>(c) < 0x20)
      return std::string("fleet.") + key + ": '" + v + "' must be one topic level (no '/', '+', '#' or control characters)";
  }
  return std::nullopt;
}

json action_state_json(const ActionState& a) {
  return {{"actionId", a.id}, {"actionType", a.type}, {"actionStatus", a.status}, {"resultDescription", a.description}};
}

}  // namespace

std::string iso8601_ms(double unix_s) {
  if (!std::isfinite(unix_s) || unix_s < 0) unix_s = 0;
  const auto secs = static_cast<std::time_t>(std::floor(unix_s));
  int ms = static_cast<int>((unix_s - std::floor(unix_s)) * 1000.0);
  if (ms > 999) ms = 999;
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

Topics make_topics(const FleetOptions& o) {
  Topics t;
  t.base = o.topic_prefix + "/" + o.interface_version + "/" + o.manufacturer + "/" + o.serial_number;
  t.connection = t.base + "/connection";
  t.state = t.base + "/state";
  t.visualization = t.base + "/visualization";
  t.order = t.base + "/order";
  t.instant_actions = t.base + "/instantActions";
  t.instant_actions_estop = t.base + "/instantActions/estop";
  t.events = t.base + "/events";
  t.runs = t.base + "/runs";
  return t;
}

std::optional<std::string> check_options(const FleetOptions& o) {
  if (auto e = check_level("topic_prefix", o.topic_prefix)) return e;
  if (auto e = check_level("interface_version", o.interface_version)) return e;
  if (auto e = check_level("manufacturer", o.manufacturer)) return e;
  if (auto e = check_level("serial_number", o.serial_number)) return e;
  if (o.tls_cert_file.empty() != o.tls_key_file.empty())
    return std::string("fleet.tls_cert_file and fleet.tls_key_file go together");
  if (o.reconnect_max_seconds < o.reconnect_min_seconds)
    return std::string("fleet.reconnect_max_seconds must be >= fleet.reconnect_min_seconds");
  try {
    (void)broker_address(o);
  } catch (const std::invalid_argument& e) {
    return std::string(e.what());
  }
  return std::nullopt;
}

BrokerAddress broker_address(const FleetOptions& o) {
  BrokerAddress a;
  a.host = o.broker_host;
  a.port = o.broker_port;
  a.tls = !o.tls_ca_file.empty() || !o.tls_cert_file.empty();
  if (!o.broker_url.empty()) {
    std::string rest;
    if (o.broker_url.rfind("mqtt://", 0) == 0) {
      rest = o.broker_url.substr(7);
    } else if (o.broker_url.rfind("mqtts://", 0) == 0) {
      rest = o.broker_url.substr(8);
      a.tls = true;
    } else {
      throw std::invalid_argument("fleet.broker_url: '" + o.broker_url + "' must start with mqtt:// or mqtts://");
    }
    if (!rest.empty() && rest.back() == '/') rest.pop_back();
    a.port = a.tls ? 8883 : 1883;
    std::string host = rest;
    if (!rest.empty() && rest.front() == '[') {  // [v6]:port
      const auto close = rest.find(']');
      if (close == std::string::npos) throw std::invalid_argument("fleet.broker_url: unclosed '['");
      host = rest.substr(1, close - 1);
      rest = rest.substr(close + 1);
      if (!rest.empty() && rest.front() != ':') throw std::invalid_argument("fleet.broker_url: junk after ']'");
      if (!rest.empty()) {
        const std::string port = rest.substr(1);
        char* end = nullptr;
        const long p = std::strtol(port.c_str(), &end, 10);
        if (port.empty() || *end || p < 1 || p > 65535)
          throw std::invalid_argument("fleet.broker_url: bad port '" + port + "'");
        a.port = static_cast<int>(p);
      }
    } else if (const auto colon = rest.rfind(':'); colon != std::string::npos) {
      host = rest.substr(0, colon);
      const std::string port = rest.substr(colon + 1);
      char* end = nullptr;
      const long p = std::strtol(port.c_str(), &end, 10);
      if (port.empty() || *end || p < 1 || p > 65535)
        throw std::invalid_argument("fleet.broker_url: bad port '" + port + "'");
      a.port = static_cast<int>(p);
    }
    if (host.empty() || host.find('/') != std::string::npos)
      throw std::invalid_argument("fleet.broker_url: '" + o.broker_url + "' names no host");
    a.host = host;
  }
  if (a.host.empty()) throw std::invalid_argument("fleet.broker_host: must not be empty");
  if (a.port < 1 || a.port > 65535) throw std::invalid_argument("fleet.broker_port: must be in 1..65535");
  return a;
}

std::string connection_json(const Header& h, std::string_view connection_state) {
  json j = header_json(h);
  j["connectionState"] = std::string(connection_state);
  return dump(j);
}

std::string_view to_string(ActionType t) {
  switch (t) {
    case ActionType::kEstop: return "estop";
    case ActionType::kReleaseEstop: return "releaseEstop";
    case ActionType::kStartPause: return "startPause";
    case ActionType::kStopPause: return "stopPause";
    case ActionType::kCancelOrder: return "cancelOrder";
    case ActionType::kStateRequest: return "stateRequest";
  }
  return "?";
}

std::optional<ActionType> parse_action_type(std::string_view s) {
  for (ActionType t : {ActionType::kEstop, ActionType::kReleaseEstop, ActionType::kStartPause,
                       ActionType::kStopPause, ActionType::kCancelOrder, ActionType::kStateRequest}) {
    if (s == to_string(t)) return t;
  }
  return std::nullopt;
}

namespace {

// An action's actionParameters (when present): releaseEstop's `to`, nothing else. False with
// refusal.description set when they cannot be obeyed.
bool read_action_parameters(const json& a, ActionType type, Action& act, ActionState& refusal) {
  if (!a.contains("actionParameters")) return true;
  const json& params = a["actionParameters"];
  bool bad = !params.is_array();
  if (!bad) {
    for (const json& p : params) {
      if (!p.is_object() || !p.contains("key") || !p["key"].is_string() || !p.contains("value")) {
        bad = true;
        break;
      }
      const std::string key = p["key"];
      if (type == ActionType::kReleaseEstop && key == "to" && p["value"].is_string()) {
        const std::string to = p["value"];
        if (to == "idle") act.release_to = runtime::Mission::kIdle;
        else if (to == "paused") act.release_to = runtime::Mission::kPaused;
        else {
          refusal.description = "releaseEstop: to must be \"idle\" or \"paused\"";
          bad = true;
          break;
        }
      } else {
        refusal.description = std::string(to_string(type)) + ": unknown parameter '" + key + "'";
        bad = true;
        break;
      }
    }
  }
  if (bad && refusal.description.empty()) refusal.description = "actionParameters must be an array of {key, value}";
  return !bad;
}

// One action at the operator door: accepted (an estop first) or refused with why.
void read_operator_action(const json& a, ActionState refusal, std::optional<ActionType> type,
                          ParsedActions& out) {
  if (refusal.id.empty()) {
    refusal.description = "actionId (a non-empty string) is required";
    out.refused.push_back(refusal);
    return;
  }
  if (!type) {
    refusal.description = "unknown actionType '" + refusal.type +
                          "' (estop, releaseEstop, startPause, stopPause, cancelOrder, stateRequest)";
    out.refused.push_back(refusal);
    return;
  }
  Action act{refusal.id, *type, runtime::Mission::kIdle};
  if (!read_action_parameters(a, *type, act, refusal)) {
    out.refused.push_back(refusal);
    return;
  }
  if (*type == ActionType::kEstop) {
    out.accepted.insert(out.accepted.begin(), act);  // the e-stop goes first
  } else {
    out.accepted.push_back(act);
  }
}

std::string string_member(const json& a, const char* key) {
  return a.is_object() && a.contains(key) && a[key].is_string() ? a[key].get<std::string>() : "";
}

}  // namespace

ParsedActions parse_instant_actions(std::string_view payload, Door door) {
  ParsedActions out;
  json root = json::parse(payload.begin(), payload.end(), nullptr, false);
  const json* actions = nullptr;
  if (root.is_object()) {
    auto it = root.find("actions");
    if (it != root.end() && it->is_array()) actions = &*it;
  }
  if (!actions) {
    if (door == Door::kStopOnly) {
      out.accepted.push_back({"unreadable", ActionType::kEstop, runtime::Mission::kIdle});
    } else {
      out.refused.push_back({"unreadable", "", "FAILED", "not an instantActions message (an object with an array 'actions')"});
    }
    return out;
  }
  bool estop_seen = false;
  for (const json& a : *actions) {
    ActionState refusal;
    refusal.status = "FAILED";
    refusal.id = string_member(a, "actionId");
    refusal.type = string_member(a, "actionType");
    const auto type = parse_action_type(refusal.type);
    if (door != Door::kStopOnly) {
      read_operator_action(a, refusal, type, out);
      continue;
    }
    // Whatever else the message holds, at this door it is an e-stop.
    if (type != ActionType::kEstop && !refusal.type.empty()) {
      refusal.description = "only estop is accepted on instantActions/estop (operators use instantActions)";
      out.refused.push_back(refusal);
    }
    if (!estop_seen) {
      out.accepted.insert(out.accepted.begin(), {refusal.id.empty() ? "unreadable" : refusal.id, ActionType::kEstop, runtime::Mission::kIdle});
      estop_seen = true;
    }
  }
  if (door == Door::kStopOnly && !estop_seen) out.accepted.push_back({"unnamed", ActionType::kEstop, runtime::Mission::kIdle});
  return out;
}

OrderResult parse_order(std::string_view payload, nav::Method default_method) {
  OrderResult r;
  json root = json::parse(payload.begin(), payload.end(), nullptr, false);
  if (!root.is_object()) {
    r.error = "an order is a JSON object";
    return r;
  }
  if (auto it = root.find("orderId"); it != root.end() && it->is_string()) r.order_id = *it;
  if (r.order_id.empty()) {
    r.error = "orderId (a non-empty string) is required";
    return r;
  }
  auto integer = [&](const char* key, std::int64_t lo, std::int64_t hi, std::optional<std::int64_t>* out) -> bool {
    auto it = root.find(key);
    if (it == root.end() || it->is_null()) return true;
    if (!it->is_number_integer() || it->get<std::int64_t>() < lo || it->get<std::int64_t>() > hi) {
      r.error = std::string(key) + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
      return false;
    }
    *out = it->get<std::int64_t>();
    return true;
  };
  std::optional<std::int64_t> update, route_id, version, day, seed;
  if (!integer("orderUpdateId", 0, INT64_MAX, &update) || !integer("routeId", 1, INT64_MAX, &route_id) ||
      !integer("routeVersion", 0, 1000000, &version) || !integer("day", 0, 1000, &day) ||
      !integer("seed", 0, INT64_MAX, &seed))
    return r;
  if (!route_id) {
    r.error = "routeId is required";
    return r;
  }
  for (const auto& [key, value] : root.items()) {
    static const char* known[] = {"headerId", "timestamp", "version", "manufacturer", "serialNumber", "protocol",
                                  "orderId", "orderUpdateId", "routeId", "routeVersion", "method", "speedMps",
                                  "day", "seed", "nodes", "edges", "zoneSetId"};
    bool ok = false;
    for (const char* k : known) ok = ok || key == k;
    if (!ok) {
      r.error = "unknown field '" + key + "'";
      return r;
    }
  }
  Order o;
  o.order_id = r.order_id;
  o.order_update_id = update.value_or(0);
  o.run.route_id = *route_id;
  o.run.version = static_cast<int>(version.value_or(0));
  o.run.method = default_method;
  if (auto it = root.find("method"); it != root.end() && !it->is_null()) {
    if (!it->is_string() || !nav::parse_method(it->get<std::string>(), &o.run.method)) {
      r.error = "method must be dcs, odometry, geometric, magnetic, mnpc, dcs_hysteresis or dcs_recovery";
      return r;
    }
  }
  if (auto it = root.find("speedMps"); it != root.end() && !it->is_null()) {
    if (!it->is_number() || !(it->get<double>() >= 0.05 && it->get<double>() <= 2.0)) {
      r.error = "speedMps must be a number in 0.05..2";
      return r;
    }
    o.run.speed_mps = it->get<double>();
  }
  o.run.day = static_cast<int>(day.value_or(1));
  if (seed) o.run.seed = static_cast<std::uint64_t>(*seed);
  r.order = std::move(o);
  return r;
}

StateView state_view(const runtime::Snapshot& s) {
  StateView v;
  v.t_s = s.t_s;
  v.mission = std::string(runtime::to_string(s.mission));
  v.estopped = s.mission == runtime::Mission::kEstopped;
  v.paused = s.mission == runtime::Mission::kPaused;
  v.driving = (s.mission == runtime::Mission::kRepeating || s.mission == runtime::Mission::kTeaching) &&
              (s.command.v_mps != 0 || s.command.omega_radps != 0);
  v.route = s.route;
  v.run = s.run;
  v.has_telemetry = s.has_telemetry;
  const nav::Telemetry& t = s.telemetry;
  if (s.has_telemetry) {
    v.d_m = t.d_m;
    v.confidence = t.localization_confidence;
    if (t.winner != nav::kNoWinner) v.winner = std::string(nav::to_string(static_cast<nav::NavigatorId>(t.winner)));
    v.stop_reason = std::string(nav::to_string(t.stop));
    v.position_initialized = true;
    v.pose = t.pose_estimate;
  } else if (s.teach_pose) {
    v.position_initialized = true;
    v.pose = *s.teach_pose;
  }
  v.v_mps = s.command.v_mps;
  v.omega_radps = s.command.omega_radps;
  for (const drivers::DeviceState& d : s.devices)
    if (d.name == "base" && d.battery) v.battery = d.battery;
  return v;
}

std::vector<ErrorItem> error_items(const std::vector<runtime::Event>& active_events) {
  std::vector<ErrorItem> out;
  for (const auto& e : active_events) {
    if (e.row.severity != "error" && e.row.severity != "critical" && e.row.severity != "warning") continue;
    out.push_back({e.row.code, e.row.severity == "warning" ? "WARNING" : "FATAL", e.row.text});
  }
  return out;
}

namespace {
json pose_json(const StateView& v) {
  return {{"x", num(v.pose.x_m)}, {"y", num(v.pose.y_m)}, {"theta", num(v.pose.theta_rad)},
          {"mapId", v.route ? v.route->name : std::string()}, {"positionInitialized", v.position_initialized}};
}
}  // namespace

std::string state_json(const Header& h, const StateView& v) {
  json j = header_json(h);
  j["orderId"] = v.order_id;
  j["orderUpdateId"] = v.order_update_id;
  j["mission"] = v.mission;
  j["driving"] = v.driving;
  j["paused"] = v.paused;
  j["estopped"] = v.estopped;
  j["route"] = v.route ? json{{"id", v.route->id}, {"name", v.route->name}, {"version", v.route->version},
                              {"lengthM", num(v.route->length_m)}}
                       : json(nullptr);
  j["run"] = v.run ? json{{"id", v.run->id}, {"method", v.run->method}} : json(nullptr);
  j["dM"] = num(v.d_m);
  j["confidence"] = num(v.confidence);
  j["winner"] = v.winner.empty() ? json(nullptr) : json(v.winner);
  j["stopReason"] = v.stop_reason.empty() ? json(nullptr) : json(v.stop_reason);
  j["agvPosition"] = pose_json(v);
  j["velocity"] = {{"vx", num(v.v_mps)}, {"omega", num(v.omega_radps)}};
  j["batteryState"] = v.battery ? json{{"batteryCharge", num(v.battery->charge_percent)}, {"batteryVoltage", num(v.battery->voltage_v)}}
                              : json(nullptr);
  j["dashboardUrl"] = v.dashboard_url;
  json actions = json::array();
  for (const auto& a : v.action_states) actions.push_back(action_state_json(a));
  j["actionStates"] = std::move(actions);
  json errors = json::array();
  for (const auto& e : v.errors)
    errors.push_back({{"errorType", e.type}, {"errorLevel", e.level}, {"errorDescription", e.description}});
  j["errors"] = std::move(errors);
  j["driverTimeS"] = num(v.t_s);
  return dump(j);
}

std::string visualization_json(const Header& h, const StateView& v) {
  json j = header_json(h);
  j["agvPosition"] = pose_json(v);
  j["velocity"] = {{"vx", num(v.v_mps)}, {"omega", num(v.omega_radps)}};
  j["mission"] = v.mission;
  j["dM"] = num(v.d_m);
  return dump(j);
}

std::string event_json(const Header& h, const runtime::Event& e) {
  json j = header_json(h);
  j["seq"] = e.seq;
  j["driverTimeS"] = num(e.row.t_s);
  j["id"] = e.row.id;
  j["severity"] = e.row.severity;
  j["code"] = e.row.code;
  j["text"] = e.row.text;
  j["active"] = e.row.active;
  return dump(j);
}

std::optional<std::string> run_end_outcome(const runtime::Event& e) {
  for (const char* outcome : {"done", "stopped", "failed", "estopped", "interrupted"}) {
    if (e.row.code == runtime::to_string(*runtime::run_end_code(outcome))) return std::string(outcome);
  }
  return std::nullopt;
}

std::string run_summary_json(const Header& h, const runtime::RunRef& run, const std::optional<runtime::RouteRef>& route,
                             const storage::RunStats& stats, const std::string& outcome) {
  json j = header_json(h);
  j["run"] = {{"id", run.id}, {"method", run.method}};
  j["route"] = route ? json{{"id", route->id}, {"name", route->name}, {"version", route->version},
                            {"lengthM", num(route->length_m)}}
                     : json(nullptr);
  j["outcome"] = outcome;
  j["distanceM"] = num(stats.distance_m);
  j["durationS"] = num(stats.duration_s);
  j["meanAbsLateralErrorM"] = num(stats.mean_abs_lateral_error_m);
  j["maxAbsLateralErrorM"] = num(stats.max_abs_lateral_error_m);
  j["switches"] = stats.switches;
  j["obstacleStops"] = stats.obstacle_stops;
  json share = json::object();
  for (int k = 0; k < 4; ++k)
    share[std::string(nav::to_string(static_cast<nav::NavigatorId>(k)))] = num(stats.drive_share[static_cast<std::size_t>(k)]);
  j["driveShare"] = std::move(share);
  return dump(j);
}

}  // namespace magnav::fleet
