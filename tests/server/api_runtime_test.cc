// The runtime under the REST layer, without the router: shutdown, the scan tap, the e-stop latch
// and its latency, timed-out commands, obstacle stalls, and run deletion in SQLite.
#include "tests/server/api_test_fixture.h"

namespace magnav::api {
namespace {

using nlohmann::json;
using testing::eventually;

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

}  // namespace
}  // namespace magnav::api
