// The MQTT payload mapping (server/fleet/payloads.*) as pure functions: no broker, no sockets.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/config/config.h"
#include "server/fleet/payloads.h"

namespace magnav::fleet {
namespace {

using nlohmann::json;

TEST(FleetTopics, VdaLayout) {
  FleetOptions o;
  o.topic_prefix = "site";
  o.interface_version = "v2";
  o.manufacturer = "acme";
  o.serial_number = "r7";
  const Topics t = make_topics(o);
  EXPECT_EQ(t.connection, "site/v2/acme/r7/connection");
  EXPECT_EQ(t.state, "site/v2/acme/r7/state");
  EXPECT_EQ(t.order, "site/v2/acme/r7/order");
  EXPECT_EQ(t.instant_actions, "site/v2/acme/r7/instantActions");
  EXPECT_EQ(t.instant_actions_estop, "site/v2/acme/r7/instantActions/estop");
  EXPECT_EQ(t.visualization, "site/v2/acme/r7/visualization");
  EXPECT_FALSE(check_options(o));
}

TEST(FleetTopics, BadLevelsNameTheKey) {
  for (const char* bad : {"a/b", "+", "#", ""}) {
    FleetOptions o;
    o.serial_number = bad;
    const auto why = check_options(o);
    ASSERT_TRUE(why) << bad;
    EXPECT_NE(why->find("fleet.serial_number"), std::string::npos) << *why;
  }
  FleetOptions o;
  o.tls_cert_file = "c.pem";
  ASSERT_TRUE(check_options(o));
  EXPECT_NE(check_options(o)->find("tls_key_file"), std::string::npos);
}

TEST(FleetBroker, UrlAndHostPort) {
  FleetOptions o;
  o.broker_host = "10.0.0.2";
  o.broker_port = 1884;
  auto a = broker_address(o);
  EXPECT_EQ(a.host, "10.0.0.2");
  EXPECT_EQ(a.port, 1884);
  EXPECT_FALSE(a.tls);
  o.broker_url = "mqtts://broker.site:8884";
  a = broker_address(o);
  EXPECT_EQ(a.host, "broker.site");
  EXPECT_EQ(a.port, 8884);
  EXPECT_TRUE(a.tls);
  o.broker_url = "mqtt://[::1]";
  a = broker_address(o);
  EXPECT_EQ(a.host, "::1");
  EXPECT_EQ(a.port, 1883);
  for (const char* bad : {"http://x", "mqtt://", "mqtt://h:0", "mqtt://h:x", "mqtt://[::1"}) {
    o.broker_url = bad;
    EXPECT_THROW(broker_address(o), std::invalid_argument) << bad;
  }
  o.broker_url.clear();
  o.tls_ca_file = "ca.pem";
  EXPECT_TRUE(broker_address(o).tls);
}

TEST(FleetActions, OperatorDoorTakesEveryKnownAction) {
  const auto p = parse_instant_actions(R"({"headerId":1,"actions":[
      {"actionId":"a1","actionType":"startPause","blockingType":"HARD"},
      {"actionId":"a2","actionType":"estop"},
      {"actionId":"a3","actionType":"releaseEstop","actionParameters":[{"key":"to","value":"paused"}]},
      {"actionId":"a4","actionType":"fly"},
      {"actionType":"stopPause"}]})",
                                       Door::kOperator);
  ASSERT_EQ(p.accepted.size(), 3u);
  EXPECT_EQ(p.accepted[0].type, ActionType::kEstop);  // the e-stop goes first
  EXPECT_EQ(p.accepted[0].id, "a2");
  EXPECT_EQ(p.accepted[1].type, ActionType::kStartPause);
  EXPECT_EQ(p.accepted[2].type, ActionType::kReleaseEstop);
  EXPECT_EQ(p.accepted[2].release_to, runtime::Mission::kPaused);
  ASSERT_EQ(p.refused.size(), 2u);
  EXPECT_EQ(p.refused[0].id, "a4");
  EXPECT_EQ(p.refused[0].status, "FAILED");
  EXPECT_NE(p.refused[0].description.find("unknown actionType 'fly'"), std::string::npos);
  EXPECT_NE(p.refused[1].description.find("actionId"), std::string::npos);
}

TEST(FleetActions, OperatorDoorRefusesWhatIsNotAMessage) {
  for (const char* bad : {"", "not json", "[]", R"({"actions":{}})", R"({"action":[]})"}) {
    const auto p = parse_instant_actions(bad, Door::kOperator);
    EXPECT_TRUE(p.accepted.empty()) << bad;
    ASSERT_EQ(p.refused.size(), 1u) << bad;
  }
  const auto p = parse_instant_actions(
      R"({"actions":[{"actionId":"r","actionType":"releaseEstop","actionParameters":[{"key":"to","value":"repeating"}]}]})",
      Door::kOperator);
  EXPECT_TRUE(p.accepted.empty());
  ASSERT_EQ(p.refused.size(), 1u);
  EXPECT_NE(p.refused[0].description.find("idle"), std::string::npos);
}

TEST(FleetActions, StopOnlyDoorEstopsWhateverThePayloadSays) {
  // Unreadable, empty of actions, or asking for something else: one e-stop each time.
  for (const char* payload : {"garbage", "{}", R"({"actions":[]})",
                              R"({"actions":[{"actionId":"x","actionType":"stopPause"}]})",
                              R"({"actions":[{"actionId":"e1","actionType":"estop"},{"actionId":"e2","actionType":"estop"}]})"}) {
    const auto p = parse_instant_actions(payload, Door::kStopOnly);
    ASSERT_EQ(p.accepted.size(), 1u) << payload;
    EXPECT_EQ(p.accepted[0].type, ActionType::kEstop) << payload;
  }
  // What it refuses is said: stopPause (resume) is an operator's act.
  const auto p = parse_instant_actions(R"({"actions":[{"actionId":"x","actionType":"stopPause"},{"actionId":"y","actionType":"releaseEstop"}]})",
                                       Door::kStopOnly);
  ASSERT_EQ(p.refused.size(), 2u);
  EXPECT_EQ(p.refused[0].id, "x");
  EXPECT_NE(p.refused[0].description.find("only estop"), std::string::npos);
  EXPECT_EQ(p.accepted[0].id, "x");  // the e-stop is answered under the message's first id
}

TEST(FleetOrder, SameRulesAsRest) {
  auto r = parse_order(R"({"orderId":"o1","orderUpdateId":2,"routeId":3,"routeVersion":4,"method":"mnpc","speedMps":0.4,"day":2,"seed":9})",
                       nav::Method::kDcsRecovery);
  ASSERT_TRUE(r.order) << r.error;
  EXPECT_EQ(r.order->order_id, "o1");
  EXPECT_EQ(r.order->order_update_id, 2);
  EXPECT_EQ(r.order->run.route_id, 3);
  EXPECT_EQ(r.order->run.version, 4);
  EXPECT_EQ(r.order->run.method, nav::Method::kMnpc);
  EXPECT_DOUBLE_EQ(*r.order->run.speed_mps, 0.4);
  EXPECT_EQ(r.order->run.day, 2);
  EXPECT_EQ(*r.order->run.seed, 9u);
  r = parse_order(R"({"orderId":"o2","routeId":1})", nav::Method::kDcsRecovery);
  ASSERT_TRUE(r.order);
  EXPECT_EQ(r.order->run.method, nav::Method::kDcsRecovery);
  EXPECT_EQ(r.order->run.version, 0);  // latest
  EXPECT_FALSE(r.order->run.speed_mps);
  const std::pair<const char*, const char*> bad[] = {
      {"[1]", "object"},
      {R"({"routeId":1})", "orderId"},
      {R"({"orderId":"o","routeId":0})", "routeId"},
      {R"({"orderId":"o"})", "routeId is required"},
      {R"({"orderId":"o","routeId":1,"speedMps":3})", "speedMps"},
      {R"({"orderId":"o","routeId":1,"method":"teleport"})", "method"},
      {R"({"orderId":"o","routeId":1,"routeVersion":1.5})", "routeVersion"},
      {R"({"orderId":"o","routeId":1,"speed":0.3})", "unknown field 'speed'"},
  };
  for (const auto& [payload, what] : bad) {
    r = parse_order(payload, nav::Method::kDcs);
    EXPECT_FALSE(r.order) << payload;
    EXPECT_NE(r.error.find(what), std::string::npos) << payload << " -> " << r.error;
  }
  EXPECT_EQ(parse_order(R"({"orderId":"o9","routeId":"x"})", nav::Method::kDcs).order_id, "o9");
}

runtime::Snapshot repeating_snapshot() {
  runtime::Snapshot s;
  s.t_s = 12.5;
  s.mission = runtime::Mission::kRepeating;
  s.route = runtime::RouteRef{1, "small", 2, 68.0};
  s.run = runtime::RunRef{5, "dcs"};
  s.command = {0.6, 0.1};
  s.has_telemetry = true;
  s.telemetry.d_m = 10.25;
  s.telemetry.localization_confidence = 0.9;
  s.telemetry.winner = static_cast<std::uint8_t>(nav::NavigatorId::kMnpc);
  s.telemetry.pose_estimate = {1.0, 2.0, 0.5};
  return s;
}

TEST(FleetState, FromSnapshot) {
  auto v = state_view(repeating_snapshot());
  v.action_states.push_back({"a1", "estop", "FINISHED", ""});
  v.errors = error_items({runtime::Event{1, {0, "estop", "critical", "estop", "emergency stop", true}},
                          runtime::Event{2, {0, "x", "info", "mission", "", true}}});
  Header h{7, 1766016000.25, "acme", "r1"};
  const json j = json::parse(state_json(h, v));
  EXPECT_EQ(j["headerId"], 7);
  EXPECT_EQ(j["timestamp"], "2025-12-18T00:00:00.250Z");
  EXPECT_EQ(j["protocol"], kProtocol);
  EXPECT_EQ(j["serialNumber"], "r1");
  EXPECT_EQ(j["mission"], "repeating");
  EXPECT_TRUE(j["driving"]);
  EXPECT_FALSE(j["estopped"]);
  EXPECT_EQ(j["route"]["version"], 2);
  EXPECT_EQ(j["run"]["id"], 5);
  EXPECT_DOUBLE_EQ(j["dM"].get<double>(), 10.25);
  EXPECT_EQ(j["winner"], "mnpc");
  EXPECT_EQ(j["stopReason"], "none");
  EXPECT_DOUBLE_EQ(j["agvPosition"]["x"].get<double>(), 1.0);
  EXPECT_TRUE(j["batteryState"].is_null());
  ASSERT_EQ(j["actionStates"].size(), 1u);
  EXPECT_EQ(j["actionStates"][0]["actionStatus"], "FINISHED");
  ASSERT_EQ(j["errors"].size(), 1u);  // info is not an error
  EXPECT_EQ(j["errors"][0]["errorLevel"], "FATAL");

  runtime::Snapshot idle;
  idle.mission = runtime::Mission::kEstopped;
  const json k = json::parse(state_json(h, state_view(idle)));
  EXPECT_TRUE(k["estopped"]);
  EXPECT_FALSE(k["driving"]);
  EXPECT_TRUE(k["dM"].is_null());
  EXPECT_TRUE(k["winner"].is_null());
  EXPECT_FALSE(k["agvPosition"]["positionInitialized"]);
}

// batteryState: the real base's report (its device's battery), null without one (simulation).
TEST(FleetState, BatteryWhenARealBaseReportsIt) {
  runtime::Snapshot s = repeating_snapshot();
  Header h{1, 0, "m", "r1"};
  s.devices.resize(3);
  s.devices[0].name = "lidar";
  s.devices[1].name = "magnetometer";
  s.devices[2].name = "base";
  EXPECT_TRUE(json::parse(state_json(h, state_view(s)))["batteryState"].is_null());  // connected, no B line
  s.devices[2].battery = drivers::BatteryState{24.15, 87};
  json b = json::parse(state_json(h, state_view(s)))["batteryState"];
  EXPECT_DOUBLE_EQ(b["batteryCharge"].get<double>(), 87);
  EXPECT_DOUBLE_EQ(b["batteryVoltage"].get<double>(), 24.15);
  s.devices[2].battery = drivers::BatteryState{nav::kNaN, 40};
  b = json::parse(state_json(h, state_view(s)))["batteryState"];
  EXPECT_DOUBLE_EQ(b["batteryCharge"].get<double>(), 40);
  EXPECT_TRUE(b["batteryVoltage"].is_null());
  s.devices[2].battery = drivers::BatteryState{12.6, nav::kNaN};
  b = json::parse(state_json(h, state_view(s)))["batteryState"];
  EXPECT_TRUE(b["batteryCharge"].is_null());
  EXPECT_DOUBLE_EQ(b["batteryVoltage"].get<double>(), 12.6);
  s.devices[0].battery = drivers::BatteryState{5, 5};  // only the base's counts
  s.devices[2].battery.reset();
  EXPECT_TRUE(json::parse(state_json(h, state_view(s)))["batteryState"].is_null());
}

TEST(FleetState, ConnectionEventsRuns) {
  Header h{0, 0, "m", "s"};
  EXPECT_EQ(json::parse(connection_json(h, "CONNECTIONBROKEN"))["connectionState"], "CONNECTIONBROKEN");
  runtime::Event end{3, {4.0, "run", "warning", std::string(runtime::to_string(runtime::EventCode::kRunEstopped)), "run 5 estopped", false}};
  ASSERT_TRUE(run_end_outcome(end));
  EXPECT_EQ(*run_end_outcome(end), "estopped");
  runtime::Event other{4, {4.0, "estop", "critical", "estop", "", true}};
  EXPECT_FALSE(run_end_outcome(other));
  const json e = json::parse(event_json(h, other));
  EXPECT_EQ(e["code"], "estop");
  EXPECT_EQ(e["seq"], 4);
  storage::RunStats stats;
  stats.distance_m = 12;
  stats.drive_share = {0.1, 0.2, 0.3, 0.4};
  const json r = json::parse(run_summary_json(h, {5, "dcs"}, runtime::RouteRef{1, "small", 2, 68}, stats, "done"));
  EXPECT_EQ(r["outcome"], "done");
  EXPECT_EQ(r["run"]["id"], 5);
  EXPECT_DOUBLE_EQ(r["driveShare"]["mnpc"].get<double>(), 0.4);
  EXPECT_TRUE(r["meanAbsLateralErrorM"].is_null());  // NaN: no ground truth
}

TEST(FleetConfig, StrictKeysWithUnits) {
  const auto c = config::parse_config(json::parse(R"({"fleet":{"enabled":true,"broker_url":"mqtt://h:1","serial_number":"r2",
      "state_period_seconds":0.5,"keepalive_seconds":6}})"), "inline");
  EXPECT_TRUE(c.fleet.enabled);
  EXPECT_EQ(c.fleet.serial_number, "r2");
  EXPECT_DOUBLE_EQ(c.fleet.state_period_seconds, 0.5);
  EXPECT_EQ(c.fleet.keepalive_seconds, 6);
  try {
    config::parse_config(json::parse(R"({"fleet":{"state_period":1}})"), "inline");
    FAIL() << "unknown key accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fleet.state_period"), std::string::npos) << e.what();
  }
  EXPECT_THROW(config::parse_config(json::parse(R"({"fleet":{"keepalive_seconds":4}})"), "inline"), config::ConfigError);
  EXPECT_FALSE(config::Config{}.fleet.enabled);  // off by default
}

}  // namespace
}  // namespace magnav::fleet
