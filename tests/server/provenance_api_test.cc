// Issue 23 items 6-8 over REST (handlers and runtime as functions, no sockets): who drives a
// teach run in the state message; the scenario a route was taught in, its true path through
// every route file format; the 409 for a run of a route from another (or an unknown) scenario
// unless confirmed; the day recorded with a run.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/api/handlers.h"
#include "server/storage/memory_store.h"
#include "tests/server/eventually.h"
#include "tests/server/fake_robot.h"

namespace magnav::api {
namespace {

using nlohmann::json;
using testing::eventually;

class ProvenanceApiTest : public ::testing::Test {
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
    register_handlers(router_, c);
    runtime_->start();
  }
  void TearDown() override { runtime_->shutdown(); }

  Response call(const std::string& method, const std::string& target, const std::string& body = "") {
    Request r;
    r.method = method;
    r.target = target;
    EXPECT_TRUE(parse_target(target, &r.path, &r.query));
    r.body = body;
    if (method != "GET") {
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
  json state() { return call_json("GET", "/api/v1/state", "", 200); }
  std::string mission() { return state()["mission"].get<std::string>(); }
  std::int64_t import_route(const std::string& name, const std::string& scenario) {
    db::RouteDocument doc;
    doc.name = name;
    doc.scenario = scenario;
    doc.map = testing::teach_corridor(nav_, 20.0);
    return call_json("POST", "/api/v1/routes/import?format=json", db::export_route(doc, db::RouteFormat::kJson),
                     201)["route_id"];
  }
  std::int64_t teach(const std::string& name) {
    EXPECT_EQ(call("POST", "/api/v1/teach/start", R"({"name":")" + name + R"("})").status, 200);
    EXPECT_TRUE(eventually([&] { return mission() == "idle" && store_.find_route(name); }, 60));
    return store_.find_route(name)->id;
  }
  std::string run_body(std::int64_t route, const std::string& extra = "") {
    return R"({"route_id":)" + std::to_string(route) + extra + "}";
  }
  void stop_run(std::int64_t run) {
    call_json("POST", "/api/v1/runs/" + std::to_string(run) + "/stop", "", 200);
    ASSERT_TRUE(eventually([&] { return mission() != "repeating" && mission() != "obstacle_stop"; }));
  }

  nav::NavOptions nav_;
  storage::MemoryStore store_;
  runtime::SteadyClock clock_;  // the teleop deadman is a wall-clock rule
  std::shared_ptr<testing::FakeWorld> world_;
  std::unique_ptr<runtime::Runtime> runtime_;
  std::unique_ptr<StateCache> cache_;
  Router router_;
};

TEST_F(ProvenanceApiTest, StateSaysWhoDrivesWhileTeaching) {
  world_->teach_omega_radps = 0.3;  // the pilot drives circles: teaching lasts until stopped
  EXPECT_TRUE(state()["teach"].is_null());
  ASSERT_EQ(call("POST", "/api/v1/teach/start", R"({"name":"circles"})").status, 200);
  ASSERT_TRUE(eventually([&] { const json s = state(); return s["mission"] == "teaching" && s["teach"]["driver"] == "pilot"; }));
  // The operator's teleop takes over (each command lives 0.5 s) ...
  ASSERT_TRUE(eventually([&] {
    (void)call("POST", "/api/v1/robot/teleop", R"({"v_mps":0.3,"omega_radps":0.0})");
    return state()["teach"]["driver"] == "teleop";
  }));
  // ... and the pilot drives again once the operator lets go.
  ASSERT_TRUE(eventually([&] { return state()["teach"]["driver"] == "pilot"; }));
  call_json("POST", "/api/v1/teach/stop", "", 200);
  EXPECT_TRUE(state()["teach"].is_null());  // not teaching: no teach block
}

TEST_F(ProvenanceApiTest, ATaughtRouteRemembersItsScenarioAndRunsWithoutConfirmation) {
  const auto id = teach("here");
  const json route = call_json("GET", "/api/v1/routes/" + std::to_string(id), "", 200);
  EXPECT_EQ(route["scenario"], "corridor");
  const json versions = call_json("GET", "/api/v1/routes/" + std::to_string(id) + "/versions", "", 200);
  EXPECT_EQ(versions[0]["scenario"], "corridor");
  EXPECT_GT(versions[0]["true_path_count"].get<int>(), 20);
  const json run = call_json("POST", "/api/v1/runs", run_body(id, R"(,"day":3,"seed":77)"), 201);
  const json stored = call_json("GET", "/api/v1/runs/" + std::to_string(run["id"].get<std::int64_t>()), "", 200);
  EXPECT_EQ(stored["day"], 3);
  EXPECT_EQ(stored["seed"], 77);
  EXPECT_EQ(stored["scenario"], "corridor");
  stop_run(run["id"]);
  // Without a day in the request: the default day (1) is recorded, and listed.
  const json second = call_json("POST", "/api/v1/runs", run_body(id), 201);
  stop_run(second["id"]);
  const json runs = call_json("GET", "/api/v1/runs", "", 200);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[1]["day"], 1);
}

TEST_F(ProvenanceApiTest, ARouteFromAnotherScenarioIsRefusedUnlessConfirmed) {
  const auto campus = import_route("from-campus", "campus");
  EXPECT_EQ(call_json("GET", "/api/v1/routes/" + std::to_string(campus), "", 200)["scenario"], "campus");
  const Response refused = call("POST", "/api/v1/runs", run_body(campus, R"(,"method":"dcs")"));
  EXPECT_EQ(refused.status, 409) << refused.body;
  const std::string detail = json::parse(refused.body)["detail"];
  EXPECT_NE(detail.find("taught in scenario 'campus'"), std::string::npos) << detail;
  EXPECT_NE(detail.find("the loaded scenario is 'corridor'"), std::string::npos) << detail;
  EXPECT_NE(detail.find("confirm_other_scenario"), std::string::npos) << detail;
  EXPECT_EQ(mission(), "idle");
  EXPECT_TRUE(call_json("GET", "/api/v1/runs", "", 200).empty());  // nothing recorded
  EXPECT_EQ(call("POST", "/api/v1/runs", run_body(campus, R"(,"confirm_other_scenario":"yes")")).status, 422);
  EXPECT_EQ(call("POST", "/api/v1/runs", run_body(campus, R"(,"confirm_other_scenario":false)")).status, 409);
  const json run = call_json("POST", "/api/v1/runs", run_body(campus, R"(,"confirm_other_scenario":true)"), 201);
  EXPECT_EQ(mission(), "repeating");
  stop_run(run["id"]);
}

TEST_F(ProvenanceApiTest, AnImportWithoutScenarioIsUnknownAndHandledTheSame) {
  const auto id = import_route("anywhere", "");
  EXPECT_TRUE(call_json("GET", "/api/v1/routes/" + std::to_string(id), "", 200)["scenario"].is_null());
  const Response refused = call("POST", "/api/v1/runs", run_body(id));
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_NE(refused.body.find("has no recorded scenario"), std::string::npos) << refused.body;
  EXPECT_NE(refused.body.find("'corridor'"), std::string::npos) << refused.body;
  // A version that does not exist is still a 404, not a scenario question.
  EXPECT_EQ(call("POST", "/api/v1/runs", run_body(id, R"(,"version":5)")).status, 404);
  const json run = call_json("POST", "/api/v1/runs", run_body(id, R"(,"confirm_other_scenario":true)"), 201);
  stop_run(run["id"]);
}

TEST_F(ProvenanceApiTest, ExportKeepsTheTruePathAndScenarioThroughEveryFormat) {
  const auto id = teach("taught");
  const std::string base = "/api/v1/routes/" + std::to_string(id) + "/versions/1";
  const json truth = call_json("GET", base + "/trajectory", "", 200);
  ASSERT_GT(truth["points"].size(), 20u);
  for (const char* fmt : {"json", "csv", "geojson"}) {
    SCOPED_TRACE(fmt);
    const Response file = call("GET", base + "/export?format=" + fmt);
    ASSERT_EQ(file.status, 200) << file.body;
    const json imported = call_json(
        "POST", std::string("/api/v1/routes/import?name=copy-") + fmt + "&format=" + fmt, file.body, 201);
    const std::string copy = "/api/v1/routes/" + std::to_string(imported["route_id"].get<std::int64_t>());
    EXPECT_EQ(call_json("GET", copy, "", 200)["scenario"], "corridor");
    // Drawn along the path the robot really drove, not the teach odometry.
    const json back = call_json("GET", copy + "/versions/1/trajectory", "", 200);
    EXPECT_EQ(back["source"], "sim_truth");
    EXPECT_EQ(back["points"], truth["points"]);
    // Runs of the copy need no confirmation: it was taught here.
    const json run = call_json("POST", "/api/v1/runs", run_body(imported["route_id"]), 201);
    stop_run(run["id"]);
  }
}

}  // namespace
}  // namespace magnav::api
