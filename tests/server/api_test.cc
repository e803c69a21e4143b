// REST handlers as functions (the fixture: api_test_fixture.h): the OpenAPI document, state,
// metrics and config, routes (import, export, management, bad input), scenarios, the state JSON.
#include "tests/server/api_test_fixture.h"

namespace magnav::api {
namespace {

using nlohmann::json;
using testing::eventually;

TEST_F(ApiTest, OpenApiListsExactlyTheRouterRoutes) {
  const json doc = json::parse(openapi_document());
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 2), "3.");
  std::set<std::string> in_doc, in_router;
  for (const auto& [path, item] : doc["paths"].items())
    for (const auto& [method, op] : item.items()) {
      std::string m = method;
      for (auto& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      in_doc.insert(m + " " + path);
    }
  for (const auto& r : router_.routes()) in_router.insert(r.method + " " + r.pattern);
  for (const auto& r : in_router) EXPECT_TRUE(in_doc.count(r)) << r << " is routed but missing from openapi.json";
  for (const auto& d : in_doc) EXPECT_TRUE(in_router.count(d)) << d << " is in openapi.json but not routed";
  // The served document is the same text.
  EXPECT_EQ(call("GET", "/api/v1/openapi.json").body, openapi_document());
}

TEST_F(ApiTest, HealthStateMetricsConfigWorld) {
  EXPECT_EQ(call("GET", "/healthz").body, R"({"status":"ok"})");
  ASSERT_TRUE(eventually([&] { return runtime_->latest() != nullptr; }));
  const json s = call_json("GET", "/api/v1/state", "", 200);
  EXPECT_EQ(s["type"], "state");
  EXPECT_EQ(s["mission"], "idle");
  EXPECT_EQ(s["driver"], "fake");
  EXPECT_EQ(s["navigators"].size(), 4u);
  EXPECT_EQ(s["navigators"][3]["name"], "mnpc");
  EXPECT_TRUE(s["truth"]["ground_truth"].get<bool>());
  EXPECT_EQ(call("GET", "/metrics").content_type.substr(0, 10), "text/plain");
  EXPECT_EQ(call_json("GET", "/api/v1/world", "", 200)["desired_path"].size(), 2u);
  const json scenarios = call_json("GET", "/api/v1/scenarios", "", 200);
  EXPECT_EQ(scenarios[0]["selected"], true);
  EXPECT_EQ(scenarios[0]["usable"], true);
  EXPECT_TRUE(scenarios[0]["problem"].is_null());
  EXPECT_EQ(scenarios[1]["usable"], false);
  EXPECT_EQ(scenarios[1]["problem"], "wheel base 0.7 m");
}

TEST_F(ApiTest, ImportExportRoundTripAndRouteManagement) {
  const auto id = import_corridor("corridor");
  auto routes = call_json("GET", "/api/v1/routes", "", 200);
  ASSERT_EQ(routes.size(), 1u);
  EXPECT_EQ(routes[0]["name"], "corridor");
  EXPECT_EQ(routes[0]["latest_version"], 1);
  const auto nodes = call_json("GET", "/api/v1/routes/" + std::to_string(id) + "/versions/1/nodes", "", 200);
  EXPECT_EQ(nodes["nodes"].size(), routes[0]["node_count"].get<std::size_t>());
  for (const char* fmt : {"csv", "geojson", "json"}) {
    const Response exp = call("GET", "/api/v1/routes/" + std::to_string(id) + "/versions/1/export?format=" + fmt);
    ASSERT_EQ(exp.status, 200) << exp.body;
    // Identical content: recognised by its checksum, no new version.
    const auto j = call_json("POST", std::string("/api/v1/routes/import?name=corridor&format=") + fmt, exp.body, 200);
    EXPECT_EQ(j["route_id"], id);
    EXPECT_EQ(j["unchanged"], true);
    EXPECT_EQ(j["version"], 1);
    EXPECT_EQ(j["message"], "unchanged, version 1");
  }
  auto versions = call_json("GET", "/api/v1/routes/" + std::to_string(id) + "/versions", "", 200);
  ASSERT_EQ(versions.size(), 1u);
  // Other content under the same name is a new version; the same again is not.
  db::RouteDocument other;
  other.name = "corridor";
  other.map = testing::teach_corridor(nav_, 20.0);
  const std::string other_json = db::export_route(other, db::RouteFormat::kJson);
  const auto j2 = call_json("POST", "/api/v1/routes/import?format=json", other_json, 201);
  EXPECT_EQ(j2["version"], 2);
  EXPECT_EQ(j2["unchanged"], false);
  EXPECT_EQ(call_json("POST", "/api/v1/routes/import?format=json", other_json, 200)["version"], 2);
  versions = call_json("GET", "/api/v1/routes/" + std::to_string(id) + "/versions", "", 200);
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_NE(versions[0]["checksum"], versions[1]["checksum"]);
  call_json("PATCH", "/api/v1/routes/" + std::to_string(id), R"({"description":"the corridor"})", 200);
  EXPECT_EQ(call_json("GET", "/api/v1/routes/" + std::to_string(id), "", 200)["description"], "the corridor");
  EXPECT_EQ(call("DELETE", "/api/v1/routes/" + std::to_string(id)).status, 204);
  EXPECT_EQ(call("GET", "/api/v1/routes/" + std::to_string(id)).status, 404);
}

TEST_F(ApiTest, BadInputGetsTheRightStatus) {
  const auto id = import_corridor("corridor");
  EXPECT_EQ(call("POST", "/api/v1/runs", "{not json").status, 400);
  EXPECT_EQ(call("POST", "/api/v1/runs", "[1,2]").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":"one"})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":1.5})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":1,"bogus":2})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":1,"method":"teleport"})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":1,"speed_mps":1e9})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":999})").status, 404);
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":1,"version":7})").status, 404);
  EXPECT_EQ(call("GET", "/api/v1/runs/42").status, 404);
  EXPECT_EQ(call("POST", "/api/v1/runs/42/pause").status, 404);
  EXPECT_EQ(call("GET", "/api/v1/routes/x").status, 400);
  EXPECT_EQ(call("PATCH", "/api/v1/routes/" + std::to_string(id), R"({"name":5})").status, 422);
  EXPECT_EQ(call("PATCH", "/api/v1/routes/77", R"({"name":"x"})").status, 404);
  EXPECT_EQ(call("POST", "/api/v1/routes/import?format=json", "{\"nodes\":[]}").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/routes/import?format=xml", "x").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/routes/import?format=csv", "d_m,oops\n1,2\n").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/robot/teleop", R"({"v_mps":"fast","omega_radps":0})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/robot/release", R"({"to":"repeating"})").status, 422);
  EXPECT_EQ(call("POST", "/api/v1/robot/release", R"({"to":"idle"})").status, 409);  // not e-stopped
  EXPECT_EQ(call("POST", "/api/v1/teach/stop").status, 409);
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":""})").status, 422);
  // A name the store would refuse is refused before teaching, not after (200 bytes at most).
  const Response long_name = call("POST", "/api/v1/teach/start", R"({"name":")" + std::string(201, 'x') + R"("})");
  EXPECT_EQ(long_name.status, 422) << long_name.body;
  EXPECT_NE(long_name.body.find("1 to 200 bytes"), std::string::npos) << long_name.body;
  // The in-memory store refuses what the database refuses.
  db::RouteDocument corridor;
  corridor.map = testing::teach_corridor(nav_, 5.0);
  EXPECT_EQ(call("POST", "/api/v1/routes/import?format=json&name=" + std::string(201, 'y'),
                 db::export_route(corridor, db::RouteFormat::kJson)).status, 422);
  EXPECT_EQ(call("GET", "/api/v1/runs/1/samples?format=xml").status, 404);
  EXPECT_EQ(call("PUT", "/healthz").status, 405);
  EXPECT_EQ(mission(), "idle");
}

// A route whose compass turns against the robot (nav/compass_check.h) is refused at import with
// the reason, and nothing is stored.
TEST_F(ApiTest, ImportRefusesARouteWhoseCompassTurnsAgainstTheRobot) {
  std::vector<nav::RouteNode> nodes;
  for (int i = 0; i <= 200; ++i) {  // 20 m, turning left at 0.1 rad per metre: 115 deg
    nav::RouteNode n;
    n.d_m = 0.1 * i;
    n.theta_rad = 0.01 * i;
    n.theta_y_rad = -0.01 * i;  // clockwise
    n.bz_gauss = 0.45;
    n.gl_m = n.gr_m = nav::kNaN;
    n.x_m = n.d_m;
    nodes.push_back(n);
  }
  db::RouteDocument doc;
  doc.name = "upside-down";
  doc.map = nav::RouteMap(nodes, 0.1);
  const Response bad = call("POST", "/api/v1/routes/import?format=json",
                            db::export_route(doc, db::RouteFormat::kJson));
  EXPECT_EQ(bad.status, 422) << bad.body;
  EXPECT_NE(bad.body.find("does not turn with the robot"), std::string::npos) << bad.body;
  EXPECT_FALSE(store_.find_route("upside-down").has_value());
  for (auto& n : nodes) n.theta_y_rad = 0.5 + n.theta_rad;  // counter-clockwise: accepted
  doc.map = nav::RouteMap(nodes, 0.1);
  call_json("POST", "/api/v1/routes/import?format=json", db::export_route(doc, db::RouteFormat::kJson), 201);
}

TEST_F(ApiTest, ScenarioIsSelectedByNameNeverByPath) {
  for (const char* name : {"/etc/passwd", "../config/magnav", "a/b", "x.json", "campus\\x"}) {
    const Response r = call("POST", "/api/v1/scenarios/select", json({{"name", name}}).dump());
    EXPECT_EQ(r.status, 422) << name << " -> " << r.body;
    EXPECT_EQ(r.body.find("root:"), std::string::npos);
  }
}

// The state names the frame of g and the turn and shift behind gl_t / gr_t (PROTOCOL.md), so the dashboard
// can lay the windows where the core laid them.
TEST(StateJson, EvidenceCarriesTheTurnOfTheWindowsAndTheirFrame) {
  runtime::Snapshot s;
  s.has_telemetry = true;
  s.telemetry.evidence.left.rotation_rad = 0.125;
  s.telemetry.evidence.right.rotation_rad = 0.0;  // that side fell back to the robot frame
  s.telemetry.evidence.left.shift_m = 0.0375;
  s.telemetry.evidence.right.shift_m = 0.0;
  s.telemetry.evidence.left.gain = 0.75;  // the left minimum clipped by the front edge
  s.telemetry.evidence.right.gain = 1.0;
  nav::NavOptions o;
  json j = state_json(s, o);
  EXPECT_EQ(j["evidence"]["gl_gain"], 0.75);
  EXPECT_EQ(j["evidence"]["gr_gain"], 1.0);
  EXPECT_EQ(j["lateral_window"]["front_edge_correction"], true);
  EXPECT_EQ(j["evidence"]["gl_rotation_rad"], 0.125);
  EXPECT_EQ(j["evidence"]["gr_rotation_rad"], 0.0);
  EXPECT_EQ(j["evidence"]["gl_shift_m"], 0.0375);
  EXPECT_EQ(j["evidence"]["gr_shift_m"], 0.0);
  EXPECT_EQ(j["lateral_window"]["frame"], "node");
  o.lateral.frame = nav::LateralFrame::kRobot;
  s.telemetry.evidence.left.rotation_rad = s.telemetry.evidence.right.rotation_rad = nav::kNaN;  // before the first scan
  s.telemetry.evidence.left.shift_m = s.telemetry.evidence.right.shift_m = nav::kNaN;
  s.telemetry.evidence.left.gain = s.telemetry.evidence.right.gain = nav::kNaN;
  j = state_json(s, o);
  EXPECT_TRUE(j["evidence"]["gl_gain"].is_null());
  EXPECT_TRUE(j["evidence"]["gl_rotation_rad"].is_null());
  EXPECT_TRUE(j["evidence"]["gr_rotation_rad"].is_null());
  EXPECT_TRUE(j["evidence"]["gl_shift_m"].is_null());
  EXPECT_EQ(j["lateral_window"]["frame"], "robot");
}

// dcs_recovery's compass bias reaches the state as applied and as learned (PROTOCOL.md): the
// dashboard says when the one it steers by has faded; before any window, learned is null.
TEST(StateJson, CompassBiasCarriesTheAppliedAndTheLearnedBias) {
  runtime::Snapshot s;
  s.has_telemetry = true;
  s.telemetry.compass_bias.state = nav::CompassBiasState::kHeld;
  s.telemetry.compass_bias.bias_rad = 0.005;
  s.telemetry.compass_bias.learned_bias_rad = 0.02;
  s.telemetry.compass_bias.travel_since_learned_m = 138.6;
  const nav::NavOptions o;
  json j = state_json(s, o);
  EXPECT_EQ(j["compass_bias"]["state"], "held");
  EXPECT_EQ(j["compass_bias"]["bias_rad"], 0.005);
  EXPECT_EQ(j["compass_bias"]["learned_bias_rad"], 0.02);
  EXPECT_EQ(j["compass_bias"]["travel_since_learned_m"], 138.6);
  s.telemetry.compass_bias = nav::CompassBiasTelemetry{};
  j = state_json(s, o);
  EXPECT_EQ(j["compass_bias"]["state"], "off");
  EXPECT_TRUE(j["compass_bias"]["learned_bias_rad"].is_null());
  EXPECT_TRUE(j["compass_bias"]["travel_since_learned_m"].is_null());
}

// The scenario list says which scenarios can be served and why the others cannot: one that does
// not load, one whose robot does not fit the nav options. Nothing is hidden.
TEST(ScenarioList, UnusableScenariosAreListedWithTheReason) {
  const std::filesystem::path dir = ::testing::TempDir() + "scenario_list_test_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(MAGNAV_SOURCE_DIR "/config/scenarios/small.json", dir / "small.json");
  { std::ofstream(dir / "broken.json") << "{ \"name\": "; }
  { std::ofstream(dir / "notes.txt") << "not a scenario"; }
  nav::NavOptions nav;
  auto list = runtime::list_scenarios(dir.string(), nav);
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].name, "broken");
  EXPECT_FALSE(list[0].usable);
  EXPECT_NE(list[0].problem.find("does not load"), std::string::npos) << list[0].problem;
  EXPECT_EQ(list[1].name, "small");
  EXPECT_TRUE(list[1].usable) << list[1].problem;
  nav.wheel_base_meters = 0.7;
  list = runtime::list_scenarios(dir.string(), nav);
  EXPECT_FALSE(list[1].usable);
  EXPECT_NE(list[1].problem.find("wheel_base"), std::string::npos) << list[1].problem;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace magnav::api
