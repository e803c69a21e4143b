// REST handlers of runs, teach and the robot (the fixture: api_test_fixture.h): a run's
// commands and read-back, deletion, the end of a route, obstacles, teach, teleop, driver failure.
#include "tests/server/api_test_fixture.h"

namespace magnav::api {
namespace {

using nlohmann::json;
using testing::eventually;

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
  // Its scan recording goes with it (and a .part a dead supervisor left); other runs' stay.
  const auto scans = [&](const std::string& which, const char* suffix = "") {
    return scan_dir_ / ("run-" + which + "-scans.mcap" + suffix);
  };
  std::ofstream(scans(run_id)) << "mcap";
  std::ofstream(scans(run_id, ".part")) << "mc";
  std::ofstream(scans("999")) << "other";
  EXPECT_EQ(call_json("GET", "/api/v1/runs/" + run_id, "", 200)["scan_recording"]["state"], "complete");
  EXPECT_EQ(call("DELETE", "/api/v1/runs/" + run_id).status, 204);
  EXPECT_FALSE(std::filesystem::exists(scans(run_id)));
  EXPECT_FALSE(std::filesystem::exists(scans(run_id, ".part")));
  EXPECT_TRUE(std::filesystem::exists(scans("999")));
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

TEST_F(ApiTest, TeleopRateLimitIsPerClient) {
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:a").status, runtime::CommandStatus::kOk);
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:a").status, runtime::CommandStatus::kTooFast);
  EXPECT_EQ(runtime_->teleop(0.2, 0.0, "ws:b").status, runtime::CommandStatus::kOk);  // another client is not refused for a's flood
}

}  // namespace
}  // namespace magnav::api
