// REST handlers and the runtime as functions: no sockets. The control loop runs on a FakeClock
// (as fast as the CPU allows, in a fixed order) with the fake corridor robot.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/storage/db_store.h"
#include "server/api/handlers.h"
#include "server/storage/memory_store.h"
#include "server/api/state_json.h"
#include "server/runtime/sim_backend.h"
#include "tests/server/fake_robot.h"
#include "tests/server/eventually.h"

namespace magnav::api {
namespace {

using nlohmann::json;

using testing::eventually;

class ApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = std::make_shared<testing::FakeWorld>();
    runtime::RuntimeOptions ro;
    ro.speed_factor = 20.0;
    runtime_ = std::make_unique<runtime::Runtime>(ro, nav_, store_, clock_, testing::fake_backend(world_));
    cache_ = std::make_unique<StateCache>(nav_);
    ApiContext c;
    c.runtime = runtime_.get();
    c.store = &store_;
    c.state_cache = cache_.get();
    c.metrics_text = [] { return std::string("magnav_test 1\n"); };
    c.list_scenarios = [] {
      return std::vector<runtime::ScenarioInfo>{{"corridor", "x/corridor.json", "test", true, ""},
                                       {"wide", "x/wide.json", "", false, "wheel base 0.7 m"}};
    };
    register_handlers(router_, c);
    runtime_->start();
  }
  void TearDown() override { runtime_->shutdown(); }

  Response call(const std::string& method, const std::string& target, const std::string& body = "",
                const std::string& auth = "") {
    Request r;
    r.method = method;
    r.target = target;
    EXPECT_TRUE(parse_target(target, &r.path, &r.query));
    r.body = body;
    r.authorization = auth;
    // As the dashboard and curl send them: JSON, or the import's format.
    if (method != "GET" && method != "HEAD") {
      r.content_type = target.find("format=csv") != std::string::npos       ? "text/csv"
                       : target.find("format=geojson") != std::string::npos ? "application/geo+json"
                                                                            : "application/json";
    }
    return router_.dispatch(r);
  }
  json call_json(const std::string& method, const std::string& target, const std::string& body, int status) {
    const Response r = call(method, target, body);
    EXPECT_EQ(r.status, status) << method << " " << target << " " << body << " -> " << r.body;
    return r.body.empty() ? json() : json::parse(r.body);
  }
  std::string mission() {
    auto s = runtime_->latest();
    return s ? std::string(runtime::to_string(s->mission)) : "";
  }
  std::int64_t import_corridor(const std::string& name, double length_m = 30.0) {
    db::RouteDocument doc{name, "", {}, std::nullopt, "corridor", {}};  // taught in the fake's world
    doc.map = testing::teach_corridor(nav_, length_m);
    const auto j = call_json("POST", "/api/v1/routes/import?format=json", db::export_route(doc, db::RouteFormat::kJson), 201);
    return j["route_id"].get<std::int64_t>();
  }

  nav::NavOptions nav_;
  storage::MemoryStore store_;
  runtime::SteadyClock clock_;  // paced at 20x: teleop deadman and rate limit are wall-clock rules
  std::shared_ptr<testing::FakeWorld> world_;
  std::unique_ptr<runtime::Runtime> runtime_;
  std::unique_ptr<StateCache> cache_;
  Router router_;
};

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

TEST_F(ApiTest, RunPauseResumeEstopReleaseStopAndReadBack) {
  const auto id = import_corridor("corridor");
  const auto run = call_json("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + R"(,"method":"dcs"})", 201);
  const auto run_id = std::to_string(run["id"].get<std::int64_t>());
  EXPECT_EQ(mission(), "repeating");
  EXPECT_EQ(call("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + "}").status, 409);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->has_telemetry && s->telemetry.d_m > 1.0; }))
      << mission() << " stop=" << nav::to_string(runtime_->latest()->telemetry.stop) << " detail="
      << runtime_->latest()->telemetry.detail.data() << " d=" << runtime_->latest()->telemetry.d_m << " cycles=" << runtime_->metrics().cycles
      << " pubs=" << runtime_->metrics().publications << " seq=" << runtime_->latest()->seq << " v=" << runtime_->latest()->command.v_mps
      << " t=" << runtime_->latest()->t_s;
  EXPECT_EQ(call("POST", "/api/v1/runs/" + run_id + "/pause").status, 200);
  EXPECT_EQ(mission(), "paused");
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->command.v_mps == 0.0; }));
  EXPECT_EQ(call("POST", "/api/v1/runs/" + run_id + "/resume").status, 200);
  EXPECT_EQ(mission(), "repeating");
  EXPECT_EQ(call("POST", "/api/v1/robot/estop").status, 200);
  EXPECT_EQ(mission(), "estopped");
  EXPECT_EQ(runtime_->latest()->command.v_mps, 0.0);
  EXPECT_EQ(call("POST", "/api/v1/runs/" + run_id + "/resume").status, 409);
  EXPECT_EQ(call("POST", "/api/v1/robot/teleop", R"({"v_mps":0.5,"omega_radps":0})").status, 409);
  // Stays stopped: many cycles later still e-stopped with a zero command.
  const auto cycles = runtime_->metrics().cycles;
  ASSERT_TRUE(eventually([&] { return runtime_->metrics().cycles > cycles + 50; }));
  EXPECT_EQ(mission(), "estopped");
  EXPECT_EQ(runtime_->latest()->command.v_mps, 0.0);
  EXPECT_EQ(call("POST", "/api/v1/robot/release", R"({"to":"paused"})").status, 200);
  EXPECT_EQ(mission(), "paused");
  EXPECT_EQ(call("POST", "/api/v1/runs/" + run_id + "/stop").status, 200);
  EXPECT_EQ(mission(), "idle");
  ASSERT_TRUE(eventually([&] { return call_json("GET", "/api/v1/runs/" + run_id, "", 200)["outcome"] == "stopped"; }));
  const auto r = call_json("GET", "/api/v1/runs/" + run_id, "", 200);
  EXPECT_GT(r["stats"]["distance_m"].get<double>(), 1.0);
  EXPECT_GT(r["sample_count"].get<int>(), 5);
  EXPECT_EQ(call_json("GET", "/api/v1/runs", "", 200).size(), 1u);
  EXPECT_GT(call_json("GET", "/api/v1/runs/" + run_id + "/samples", "", 200).size(), 5u);
  const Response csv = call("GET", "/api/v1/runs/" + run_id + "/samples?format=csv");
  EXPECT_EQ(csv.content_type.substr(0, 8), "text/csv");
  EXPECT_EQ(csv.body.substr(0, 8), "t_s,d_m,");
  EXPECT_EQ(call("GET", "/api/v1/runs/" + run_id + "/transitions?format=csv").status, 200);
  // The run as an MCAP file (its content: run_mcap_test.cc and tests/web/mcap.test.mjs).
  const Response mcap = call("GET", "/api/v1/runs/" + run_id + "/export?format=mcap");
  EXPECT_EQ(mcap.status, 200) << mcap.body;
  EXPECT_EQ(mcap.content_type, "application/octet-stream");
  EXPECT_EQ(mcap.body.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
  EXPECT_GT(mcap.body.size(), 1000u);
  EXPECT_EQ(call("GET", "/api/v1/runs/" + run_id + "/export").status, 200);  // mcap by default
  EXPECT_EQ(call("GET", "/api/v1/runs/" + run_id + "/export?format=csv").status, 400);
  EXPECT_EQ(call("GET", "/api/v1/runs/999/export?format=mcap").status, 404);
  EXPECT_EQ(call("DELETE", "/api/v1/routes/" + std::to_string(id)).status, 409);
  EXPECT_EQ(call("DELETE", "/api/v1/routes/" + std::to_string(id) + "?force=true").status, 204);
}

TEST_F(ApiTest, DeleteRunRefusesTheActiveRunAndRemovesAFinishedOne) {
  const auto id = import_corridor("corridor");
  const auto run = call_json("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + "}", 201);
  const auto run_id = std::to_string(run["id"].get<std::int64_t>());
  const Response active = call("DELETE", "/api/v1/runs/" + run_id);
  EXPECT_EQ(active.status, 409);
  EXPECT_NE(active.body.find("active run"), std::string::npos) << active.body;
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->has_telemetry && s->telemetry.d_m > 0.5; }));
  EXPECT_EQ(call("POST", "/api/v1/runs/" + run_id + "/stop").status, 200);
  ASSERT_TRUE(eventually([&] { return call_json("GET", "/api/v1/runs/" + run_id, "", 200)["outcome"] == "stopped"; }));
  EXPECT_GT(store_.samples(run["id"].get<std::int64_t>()).size(), 0u);
  EXPECT_EQ(call("DELETE", "/api/v1/runs/" + run_id).status, 204);
  EXPECT_EQ(call("GET", "/api/v1/runs/" + run_id).status, 404);
  EXPECT_EQ(call("GET", "/api/v1/runs/" + run_id + "/samples").status, 404);
  EXPECT_EQ(call_json("GET", "/api/v1/runs", "", 200).size(), 0u);
  EXPECT_EQ(call("DELETE", "/api/v1/runs/" + run_id).status, 404);
  EXPECT_EQ(call("GET", "/api/v1/routes/" + std::to_string(id)).status, 200);  // the route stays
}

TEST_F(ApiTest, DeleteRunNeedsTheOperatorToken) {
  router_.set_operator_token("secret");
  const Response viewer = call("DELETE", "/api/v1/runs/1");
  EXPECT_EQ(viewer.status, 401);
  EXPECT_EQ(call("DELETE", "/api/v1/runs/1", "", "Bearer wrong").status, 403);
  EXPECT_EQ(call("DELETE", "/api/v1/runs/1", "", "Bearer secret").status, 404);
}

TEST(DeleteRun, SqliteDeletesAFinishedRunWithItsRecordsAndRefusesARunningOne) {
  const std::string path = ::testing::TempDir() + "delete_run_test_" + std::to_string(::getpid()) + ".db";
  for (const char* ext : {"", "-wal", "-shm", ".estop-latch", ".session"}) std::filesystem::remove(path + ext);
  {
    storage::DbStore store(path, {});
    nav::NavOptions nav;
    const auto saved = store.save_route("corridor", "", testing::teach_corridor(nav, 10.0), {});
    storage::RunInfo info;
    info.route_id = saved.route_id;
    info.version = saved.version;
    info.method = "dcs";
    info.scenario = "corridor";
    info.seed = 7;
    const auto run = store.create_run(info);
    EXPECT_EQ(store.delete_run(run), storage::RunDeleteResult::kRunning);
    store.finish_run(run, 1.0e9, "stopped", {});
    EXPECT_EQ(store.delete_run(run), storage::RunDeleteResult::kDeleted);
    EXPECT_FALSE(store.get_run(run));
    EXPECT_TRUE(store.samples(run).empty());
    EXPECT_EQ(store.delete_run(run), storage::RunDeleteResult::kNotFound);
    EXPECT_EQ(store.list_versions(saved.route_id).size(), 1u);
  }
  for (const char* ext : {"", "-wal", "-shm", ".estop-latch", ".session"}) std::filesystem::remove(path + ext);
}

TEST_F(ApiTest, RunCompletesAtTheRouteEnd) {
  const auto id = import_corridor("short", 8.0);
  const auto run = call_json("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + "}", 201);
  ASSERT_TRUE(eventually([&] { return mission() == "done" || mission() == "failed"; }, 60));
  EXPECT_EQ(mission(), "done");
  ASSERT_TRUE(eventually([&] {
    return call_json("GET", "/api/v1/runs/" + std::to_string(run["id"].get<int>()), "", 200)["outcome"] == "done";
  }));
}

TEST_F(ApiTest, ObstacleStopInsideRepeating) {
  const auto id = import_corridor("corridor");
  call_json("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + "}", 201);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->has_telemetry && s->telemetry.d_m > 0.5; }));
  world_->obstacle = true;
  ASSERT_TRUE(eventually([&] { return mission() == "obstacle_stop"; }));
  EXPECT_EQ(runtime_->latest()->command.v_mps, 0.0);
  world_->obstacle = false;
  ASSERT_TRUE(eventually([&] { return mission() == "repeating"; }));
}

TEST_F(ApiTest, TeachStoresAVersionAndEstopWinsWhileTeaching) {
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"taught"})").status, 200);
  EXPECT_EQ(mission(), "teaching");
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"again"})").status, 409);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->teach_nodes > 20; }));
  const auto stored = call_json("POST", "/api/v1/teach/stop", "", 200);
  EXPECT_EQ(stored["version"], 1);
  EXPECT_EQ(mission(), "idle");
  EXPECT_TRUE(store_.find_route("taught"));
  // The true teach path (ground truth of the fake world, one pose per node) for drawing the
  // route in the world frame; an imported route has none.
  const std::int64_t taught_id = store_.find_route("taught")->id;
  const auto traj = call_json("GET", "/api/v1/routes/" + std::to_string(taught_id) + "/versions/1/trajectory", "", 200);
  EXPECT_EQ(traj["source"], "sim_truth");
  ASSERT_GT(traj["points"].size(), 20u);
  EXPECT_NEAR(traj["points"][0][1].get<double>(), 0.0, 0.05) << "the corridor centre";
  const std::int64_t imported = import_corridor("imported");
  const auto none = call_json("GET", "/api/v1/routes/" + std::to_string(imported) + "/versions/1/trajectory", "", 200);
  EXPECT_EQ(none["source"], "none");
  EXPECT_TRUE(none["points"].empty());
  EXPECT_EQ(call("GET", "/api/v1/routes/" + std::to_string(taught_id) + "/versions/9/trajectory").status, 404);
  // Teaching again until the pilot is done stores version 2 by itself.
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"taught"})").status, 200);
  ASSERT_TRUE(eventually([&] { return mission() == "idle" && store_.find_route("taught")->latest_version == 2; }, 60));
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"third"})").status, 200);
  EXPECT_EQ(call("POST", "/api/v1/robot/estop").status, 200);
  EXPECT_EQ(mission(), "estopped");
  EXPECT_EQ(call("POST", "/api/v1/robot/release", R"({"to":"paused"})").status, 409);
  EXPECT_EQ(call("POST", "/api/v1/robot/release", R"({"to":"idle"})").status, 200);
  EXPECT_EQ(mission(), "idle");
}

// An upside-down compass is caught when the teach run ends: nothing is stored, the reason is
// returned and raised as an alert.
TEST_F(ApiTest, TeachWithACompassThatTurnsAgainstTheRobotIsRefused) {
  world_->compass_clockwise = true;
  world_->teach_omega_radps = 0.3;  // circles: 2 m radius, 0.3 rad per 0.6 m
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"upside-down"})").status, 200);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->teach_nodes > 100; }));
  const Response r = call("POST", "/api/v1/teach/stop");
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_NE(r.body.find("does not turn with the robot"), std::string::npos) << r.body;
  EXPECT_FALSE(store_.find_route("upside-down").has_value());
  EXPECT_EQ(mission(), "idle");
  bool alert = false;
  for (const auto& e : runtime_->active_events())
    alert = alert || (e.row.code == "teach_failed" && e.row.text.find("does not turn") != std::string::npos);
  EXPECT_TRUE(alert);
  // The same teach with the compass the right way round is stored.
  world_->compass_clockwise = false;
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"upright"})").status, 200);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->teach_nodes > 100; }));
  EXPECT_EQ(call("POST", "/api/v1/teach/stop").status, 200);
  EXPECT_TRUE(store_.find_route("upright").has_value());
}

// Driving into something while teaching (sim ground truth) ends the teach run at once: the
// robot stops, nothing is stored, and the alert says where.
TEST_F(ApiTest, ACollisionWhileTeachingStopsItAndStoresNothing) {
  EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"into-the-wall"})").status, 200);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->teach_nodes > 20; }));
  world_->collided = true;
  ASSERT_TRUE(eventually([&] { return mission() == "idle"; }));
  world_->collided = false;
  EXPECT_FALSE(store_.find_route("into-the-wall").has_value());
  bool alert = false;
  for (const auto& e : runtime_->active_events())
    alert = alert || (e.row.code == "teach_failed" && e.row.text.find("drove into something at (") != std::string::npos);
  EXPECT_TRUE(alert);
  EXPECT_EQ(call("POST", "/api/v1/teach/stop").status, 409) << "nothing left to stop";
}

TEST_F(ApiTest, TeleopHasADeadmanAndARateLimit) {
  EXPECT_EQ(call("POST", "/api/v1/robot/teleop", R"({"v_mps":0.4,"omega_radps":0.1})").status, 200);
  EXPECT_EQ(call("POST", "/api/v1/robot/teleop", R"({"v_mps":0.4,"omega_radps":0.1})").status, 429);
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->command.v_mps > 0.3; }));
  // 0.5 s (wall) later the command is gone.
  ASSERT_TRUE(eventually([&] { auto s = runtime_->latest(); return s && s->command.v_mps == 0.0; }));
}

TEST_F(ApiTest, DriverFailureFailsTheRunAndStopsTheRobot) {
  const auto id = import_corridor("corridor");
  call_json("POST", "/api/v1/runs", R"({"route_id":)" + std::to_string(id) + "}", 201);
  world_->fail = true;
  ASSERT_TRUE(eventually([&] { return mission() == "failed"; }));
  EXPECT_EQ(runtime_->latest()->command.v_mps, 0.0);
}

TEST(RuntimeShutdown, AbortsTheRunAndMarksLeftoversOnRestart) {
  nav::NavOptions nav;
  storage::MemoryStore store;
  runtime::FakeClock clock;
  auto world = std::make_shared<testing::FakeWorld>();
  const auto route = store.create_route("c", "");
  store.add_version(route, testing::teach_corridor(nav, 20), {});
  {
    runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(world));
    rt.start();
    runtime::RunRequest rr;
    rr.route_id = route;
    ASSERT_EQ(rt.start_run(rr).status, runtime::CommandStatus::kCreated);
    rt.shutdown();
    EXPECT_EQ(rt.latest()->command.v_mps, 0.0);
    EXPECT_EQ(rt.latest()->mission, runtime::Mission::kIdle);
  }
  EXPECT_EQ(store.list_runs().at(0).outcome, "interrupted");
  // A crash leaves a run "running": the next start marks it.
  storage::RunInfo left;
  left.route_id = route;
  left.outcome = "running";
  store.create_run(left);
  runtime::Runtime again({}, nav, store, clock, testing::fake_backend(world));
  EXPECT_EQ(store.list_runs().at(1).outcome, "interrupted");
}

// The scan tap sees every scan of a run with the run's id, then the run's end with its outcome,
// and nothing outside runs (idle cycles scan too).
TEST(ScanTap, EveryScanOfARunThenItsEnd) {
  nav::NavOptions nav;
  storage::MemoryStore store;
  runtime::FakeClock clock;
  auto world = std::make_shared<testing::FakeWorld>();
  const auto route = store.create_route("c", "");
  store.add_version(route, testing::teach_corridor(nav, 8), {});
  std::mutex m;
  std::vector<runtime::ScanTapItem> items;
  runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(world));
  rt.set_scan_tap([&](runtime::ScanTapItem&& item) {
    std::lock_guard lock(m);
    items.push_back(std::move(item));
  });
  rt.start();
  runtime::RunRequest rr;
  rr.route_id = route;
  const auto started = rt.start_run(rr);
  ASSERT_EQ(started.status, runtime::CommandStatus::kCreated);
  ASSERT_TRUE(eventually([&] { return rt.latest()->mission == runtime::Mission::kDone; }, 60));
  rt.shutdown();
  std::lock_guard lock(m);
  ASSERT_GT(items.size(), 10U);
  for (std::size_t i = 0; i + 1 < items.size(); ++i) {
    EXPECT_FALSE(items[i].run_ended);
    EXPECT_EQ(items[i].run_id, started.id);
    EXPECT_EQ(items[i].scan.ranges_m.size(), 1081U);
    if (i > 0) {
      EXPECT_GT(items[i].t_s, items[i - 1].t_s);
    }
  }
  EXPECT_TRUE(items.back().run_ended);
  EXPECT_EQ(items.back().run_id, started.id);
  EXPECT_EQ(items.back().outcome, "done");
}

// ISO 13850: a restart never lifts an e-stop. The latch is written before the e-stop is
// acknowledged and cleared by the release; the next runtime on the same store starts e-stopped
// with the original reason, and nothing but a release moves it.
void expect_latch_survives_restart(storage::RouteStore& store) {
  nav::NavOptions nav;
  runtime::FakeClock clock;
  auto world = std::make_shared<testing::FakeWorld>();
  EXPECT_FALSE(store.estop_latch());
  {
    runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(world));
    rt.start();
    ASSERT_EQ(rt.estop("rest").status, runtime::CommandStatus::kOk);
    ASSERT_TRUE(store.estop_latch());
    EXPECT_NE(store.estop_latch()->find("emergency stop (rest)"), std::string::npos) << *store.estop_latch();
    ASSERT_EQ(rt.estop("websocket").status, runtime::CommandStatus::kOk);  // a second e-stop keeps the first reason
    EXPECT_NE(store.estop_latch()->find("(rest)"), std::string::npos) << *store.estop_latch();
    rt.shutdown();  // a clean stop keeps it too
  }
  {
    runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(world));
    EXPECT_EQ(rt.latest() ? rt.latest()->mission : runtime::Mission::kEstopped, runtime::Mission::kEstopped);
    rt.start();
    EXPECT_EQ(rt.teleop(0.5, 0.0).status, runtime::CommandStatus::kConflict);
    const auto events = rt.active_events();
    ASSERT_FALSE(events.empty());
    bool latched_event = false;
    for (const auto& e : events)
      latched_event |= e.row.code == "estop" && e.row.text.find("latched before the restart") != std::string::npos &&
                       e.row.text.find("(rest)") != std::string::npos;
    EXPECT_TRUE(latched_event);
    EXPECT_EQ(rt.release(runtime::Mission::kIdle).status, runtime::CommandStatus::kOk);
    EXPECT_FALSE(store.estop_latch());
    rt.shutdown();
  }
  runtime::Runtime after({}, nav, store, clock, testing::fake_backend(world));
  after.start();
  EXPECT_EQ(after.teleop(0.2, 0.0).status, runtime::CommandStatus::kOk);  // released for good: idle, teleop allowed
  after.shutdown();
}

TEST(EstopLatch, SurvivesARestartInMemory) {
  storage::MemoryStore store;
  expect_latch_survives_restart(store);
}

TEST(EstopLatch, SurvivesARestartInSqlite) {
  const std::string path = ::testing::TempDir() + "estop_latch_test_" + std::to_string(::getpid()) + ".db";
  for (const char* ext : {"", "-wal", "-shm", ".estop-latch", ".session"}) std::filesystem::remove(path + ext);
  {
    storage::DbStore store(path, {});
    expect_latch_survives_restart(store);
    runtime::FakeClock clock;
    nav::NavOptions nav;
    runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(std::make_shared<testing::FakeWorld>()));
    rt.start();
    ASSERT_EQ(rt.estop("rest").status, runtime::CommandStatus::kOk);
    // No shutdown, no flush: the process "dies" here; a fresh connection must see the latch.
  }
  storage::DbStore reopened(path, {});
  ASSERT_TRUE(reopened.estop_latch());
  EXPECT_NE(reopened.estop_latch()->find("emergency stop (rest)"), std::string::npos);
  for (const char* ext : {"", "-wal", "-shm", ".estop-latch", ".session"}) std::filesystem::remove(path + ext);
}

// The e-stop's latency is measured in two parts, both in /metrics: to the loop having stopped
// the robot, and to the acknowledgement (the latch durable). A store whose latch takes 0.3 s
// shows in the second only.
TEST(EstopLatch, LatencyIsMeasuredToTheStopAndToTheDurableLatch) {
  struct SlowLatchStore final : storage::MemoryStore {
    runtime::FakeClock* clock = nullptr;
    void latch_estop(const std::string& reason) override {
      clock->advance(0.3);
      storage::MemoryStore::latch_estop(reason);
    }
  };
  SlowLatchStore store;
  runtime::FakeClock clock;
  store.clock = &clock;
  nav::NavOptions nav;
  runtime::Runtime rt({}, nav, store, clock, testing::fake_backend(std::make_shared<testing::FakeWorld>()));
  rt.start();
  EXPECT_EQ(rt.metrics().estops, 0u);
  ASSERT_EQ(rt.estop("rest").status, runtime::CommandStatus::kOk);
  const auto m = rt.metrics();
  EXPECT_EQ(m.estops, 1u);
  EXPECT_GE(m.estop_applied_p99_s, 0.0);
  EXPECT_GE(m.estop_acknowledged_p99_s - m.estop_applied_p99_s, 0.3 - 1e-6);
  EXPECT_EQ(m.estop_acknowledged_max_s, m.estop_acknowledged_p99_s);
  EXPECT_EQ(rt.release(runtime::Mission::kIdle).status, runtime::CommandStatus::kOk);
  EXPECT_EQ(rt.metrics().estops, 1u);  // a release is not an e-stop
  rt.shutdown();
}

// A command whose caller gave up is cancelled, never run later: the loop is held inside the
// driver's cycle (a stall) while start_teach waits; it answers 503 and, once the loop runs
// again, the robot stays idle. An e-stop queued behind it goes first.
TEST(RuntimeCommands, ATimedOutCommandIsCancelledNotRunLater) {
  nav::NavOptions nav;
  storage::MemoryStore store;
  runtime::SteadyClock clock;
  runtime::RuntimeOptions ro;
  ro.command_timeout_seconds = 0.05;
  auto world = std::make_shared<testing::FakeWorld>();
  runtime::Runtime rt(ro, nav, store, clock, testing::fake_backend(world));
  rt.start();
  world->close_gate_and_wait_for_loop();
  const auto r = rt.start_teach("late", "");
  EXPECT_EQ(r.status, runtime::CommandStatus::kUnavailable);
  EXPECT_NE(r.detail.find("cancelled"), std::string::npos) << r.detail;
  world->open_gate();
  const auto cycles = rt.metrics().cycles;
  ASSERT_TRUE(eventually([&] { return rt.metrics().cycles > cycles + 20; }));
  EXPECT_EQ(rt.latest()->mission, runtime::Mission::kIdle);
  EXPECT_TRUE(store.list_routes().empty());
  rt.shutdown();
}

// An obstacle stop that outlasts obstacle_stall_alert_seconds (driver time) pauses the run with
// an alert that names the cause; the obstacle going away does not move the robot on, only the
// operator's resume does, and that clears the alert.
TEST(ObstacleStall, PausesWithTheCauseAndOnlyResumeGoesOn) {
  nav::NavOptions nav;
  storage::MemoryStore store;
  runtime::FakeClock clock;
  runtime::RuntimeOptions ro;
  ro.obstacle_stall_alert_seconds = 5.0;
  auto world = std::make_shared<testing::FakeWorld>();
  const auto route = store.create_route("c", "");
  store.add_version(route, testing::teach_corridor(nav, 40), {});
  runtime::Runtime rt(ro, nav, store, clock, testing::fake_backend(world));
  rt.start();
  runtime::RunRequest rr;
  rr.route_id = route;
  ASSERT_EQ(rt.start_run(rr).status, runtime::CommandStatus::kCreated);
  auto mission = [&] { return rt.latest() ? rt.latest()->mission : runtime::Mission::kIdle; };
  ASSERT_TRUE(eventually([&] { auto s = rt.latest(); return s && s->has_telemetry && s->telemetry.d_m > 1.0; }));
  world->obstacle = true;
  // The fake clock runs free: the 5 s in obstacle_stop can pass between two polls on a loaded
  // machine, so the test waits for the pause and reads the obstacle stop from the run's stats.
  ASSERT_TRUE(eventually([&] { return mission() == runtime::Mission::kPaused; }));
  EXPECT_GE(rt.latest()->stats.obstacle_stops, 1);
  EXPECT_EQ(rt.latest()->command.v_mps, 0.0);
  auto stall = [&]() -> std::optional<runtime::Event> {
    for (const auto& e : rt.active_events())
      if (e.row.id == "stall") return e;
    return std::nullopt;
  };
  const auto alert = stall();
  ASSERT_TRUE(alert);
  EXPECT_EQ(alert->row.code, "obstacle_stall");
  EXPECT_EQ(alert->row.severity, "error");
  EXPECT_NE(alert->row.text.find("obstacle has stood in the stop box for 5 s"), std::string::npos) << alert->row.text;
  EXPECT_NE(alert->row.text.find("0.60 m ahead"), std::string::npos) << alert->row.text;  // the fake pole
  EXPECT_NE(alert->row.text.find("eligible before the stop: odometry"), std::string::npos) << alert->row.text;
  // The obstacle goes away: the robot stays paused.
  world->obstacle = false;
  const auto cycles = rt.metrics().cycles;
  ASSERT_TRUE(eventually([&] { return rt.metrics().cycles > cycles + 200; }));
  EXPECT_EQ(mission(), runtime::Mission::kPaused);
  EXPECT_EQ(rt.latest()->command.v_mps, 0.0);
  ASSERT_EQ(rt.resume(rt.latest()->run->id).status, runtime::CommandStatus::kOk);
  EXPECT_EQ(mission(), runtime::Mission::kRepeating);
  EXPECT_FALSE(stall());
  rt.shutdown();
}

TEST_F(ApiTest, TeleopRateLimitIsPerClient) {
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:a").status, runtime::CommandStatus::kOk);
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:a").status, runtime::CommandStatus::kTooFast);
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:b").status, runtime::CommandStatus::kOk);  // another client is not refused for a's flood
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
