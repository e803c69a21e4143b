// The runtime's one recording path: telemetry and truth go to the store's run sink; the stored
// samples are the live telemetry's fields; no storage call (run creation, a run's end, a route
// save) runs on the control-loop thread; failures and drops reach the operator as events.
// The loop runs as fast as it can on the steady clock; waits poll a condition (no sleeps).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "db/database.h"
#include "server/storage/db_store.h"
#include "server/storage/memory_store.h"
#include "tests/server/fake_robot.h"

namespace magnav::api {
namespace {

template <typename Pred>
bool eventually(Pred pred, double timeout_s = 60.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::yield();
  }
  return pred();
}

// Which thread called the store's writing methods.
template <typename Base>
class ThreadRecording : public Base {
 public:
  using Base::Base;
  using Base::save_route;
  std::int64_t create_run(const storage::RunInfo& r) override {
    note("create_run");
    return Base::create_run(r);
  }
  void finish_run(std::int64_t id, double ended, const std::string& outcome, const storage::RunStats& s) override {
    note("finish_run");
    if (fail_finish) throw std::runtime_error("finish_run refused by the test");
    Base::finish_run(id, ended, outcome, s);
  }
  storage::RouteStore::SavedVersion save_route(const std::string& name, const std::string& description,
                                      const nav::RouteMap& map, const std::vector<nav::Pose2>& traj,
                                      const storage::RouteOrigin& origin) override {
    note("save_route");
    return Base::save_route(name, description, map, traj, origin);
  }
  bool discard_run(std::int64_t id) override {
    note("discard_run");
    return Base::discard_run(id);
  }
  std::vector<std::pair<std::string, std::thread::id>> calls() {
    std::lock_guard l(m_);
    return calls_;
  }
  std::atomic<bool> fail_finish{false};

 private:
  void note(const char* what) {
    std::lock_guard l(m_);
    calls_.emplace_back(what, std::this_thread::get_id());
  }
  std::mutex m_;
  std::vector<std::pair<std::string, std::thread::id>> calls_;
};

// What the loop published: its thread, the event codes, the telemetry of every run cycle.
struct Published {
  std::mutex m;
  std::thread::id loop;
  std::multiset<std::string> codes;
  std::map<double, nav::Telemetry> telemetry;  // by stamp
  std::optional<drivers::GroundTruth> last_truth;
  std::map<double, drivers::GroundTruth> truth;
  bool has(const std::string& c) {
    std::lock_guard l(m);
    return codes.count(c) > 0;
  }
};

std::unique_ptr<runtime::Runtime> make_runtime(const nav::NavOptions& nav, storage::RouteStore& store,
                                               runtime::Clock& clock, Published& pub,
                                               std::shared_ptr<testing::FakeWorld> world) {
  runtime::RuntimeOptions ro;
  ro.speed_factor = 0.0;     // as fast as possible
  ro.publish_rate_hz = 0.0;  // every cycle
  auto rt = std::make_unique<runtime::Runtime>(ro, nav, store, clock, testing::fake_backend(std::move(world)));
  rt->set_publish_hook([&pub](std::shared_ptr<const runtime::Snapshot> s) {
    std::lock_guard l(pub.m);
    pub.loop = std::this_thread::get_id();
    for (const auto& e : s->events) pub.codes.insert(e.row.code);
    if (s->run && s->has_telemetry && pub.telemetry.size() < 100000) {
      pub.telemetry[s->telemetry.stamp_s] = s->telemetry;
      if (s->truth) pub.truth[s->telemetry.stamp_s] = *s->truth;
    }
  });
  return rt;
}

std::string mission(runtime::Runtime& rt) {
  auto s = rt.latest();
  return s ? std::string(runtime::to_string(s->mission)) : "";
}

class RunSinkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(MAGNAV_BINARY_DIR) / "test-tmp" / ("run-sink-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db::Database create((dir_ / "m.db").string());  // created and migrated
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  nav::NavOptions nav_;
  runtime::SteadyClock clock_;
};

TEST_F(RunSinkTest, StoredSamplesAreTheLiveTelemetryAndNoStorageRunsOnTheLoop) {
  ThreadRecording<storage::DbStore> store((dir_ / "m.db").string(), db::DbOptions{});
  Published pub;
  auto world = std::make_shared<testing::FakeWorld>();
  auto rt = make_runtime(nav_, store, clock_, pub, world);
  rt->start();
  // Teach: the pilot drives to the end; the route is saved by the writer, announced as an event.
  ASSERT_TRUE(rt->start_teach("corridor", "").ok());
  ASSERT_TRUE(eventually([&] { return pub.has("route_stored"); })) << mission(*rt);
  const auto route = store.find_route("corridor");
  ASSERT_TRUE(route);
  runtime::RunRequest req;
  req.route_id = route->id;
  // A start the loop refuses (e-stopped) leaves no run behind.
  ASSERT_TRUE(rt->estop("test").ok());
  EXPECT_EQ(rt->start_run(req).status, runtime::CommandStatus::kConflict);
  EXPECT_TRUE(store.list_runs().empty());
  ASSERT_TRUE(rt->release(runtime::Mission::kIdle).ok());
  const auto started = rt->start_run(req);
  ASSERT_EQ(started.status, runtime::CommandStatus::kCreated) << started.detail;
  ASSERT_TRUE(eventually([&] { return pub.has("run_done"); })) << mission(*rt);
  rt->shutdown();
  EXPECT_EQ(store.list_runs().size(), 1u);
  const auto run = store.get_run(started.id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->outcome, "done");

  // No storage call on the loop thread.
  std::set<std::string> seen;
  for (const auto& [what, thread] : store.calls()) {
    seen.insert(what);
    EXPECT_NE(thread, pub.loop) << what << " ran on the control-loop thread";
  }
  EXPECT_EQ(seen, (std::set<std::string>{"create_run", "discard_run", "finish_run", "save_route"}));

  // The stored samples hold what the live telemetry held at the same stamp.
  const auto samples = store.samples(started.id);
  ASSERT_GT(samples.size(), 20u);
  std::size_t compared = 0, ineligible = 0;
  for (const auto& s : samples) {
    const auto it = pub.telemetry.find(s.t_s);
    if (it == pub.telemetry.end()) continue;
    const nav::Telemetry& t = it->second;
    ++compared;
    EXPECT_EQ(s.node_index, t.node_index);
    EXPECT_EQ(s.winner, t.winner);
    EXPECT_DOUBLE_EQ(s.d_m, t.d_m);
    EXPECT_DOUBLE_EQ(s.loc_theta_rad, t.theta_rad);
    for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
      const auto& n = t.navigators[i];
      EXPECT_DOUBLE_EQ(s.priority[i], n.priority);
      EXPECT_DOUBLE_EQ(s.navigators[i].alpha, n.alpha);
      EXPECT_EQ(s.navigators[i].eligible, n.eligible ? 1 : 0);
      EXPECT_EQ(s.navigators[i].why_not, n.why_not);
      if (!n.eligible) ++ineligible;
    }
    if (std::isfinite(t.pm)) {
      EXPECT_DOUBLE_EQ(s.pm, t.pm);
    }
    if (std::isfinite(t.evidence.left.g_t_m)) {
      EXPECT_DOUBLE_EQ(s.gl_t_m, t.evidence.left.g_t_m);
    }
    if (std::isfinite(t.evidence.bz_t_gauss)) {
      EXPECT_DOUBLE_EQ(s.bz_t_gauss, t.evidence.bz_t_gauss);
    }
    EXPECT_EQ(s.lidar_reliable, t.lidar_reliable ? 1 : 0);
    const auto truth = pub.truth.find(s.t_s);
    if (truth != pub.truth.end()) {
      EXPECT_DOUBLE_EQ(s.true_theta_rad, truth->second.pose.theta_rad);
    }
  }
  // Every stored sample is a published cycle, but the last: its cycle ended the run, and the
  // publication after it has no run any more.
  EXPECT_GE(compared + 1, samples.size());
  std::printf("run sink: %zu samples compared with the live telemetry, %zu ineligible navigator entries\n",
              compared, ineligible);
}

TEST_F(RunSinkTest, AFailedWriteReachesTheOperatorAsAnEvent) {
  ThreadRecording<storage::MemoryStore> store;
  store.fail_finish = true;
  const auto id = store.create_route("corridor", "");
  store.add_version(id, testing::teach_corridor(nav_, 8.0), {});
  Published pub;
  auto rt = make_runtime(nav_, store, clock_, pub, std::make_shared<testing::FakeWorld>());
  rt->start();
  runtime::RunRequest req;
  req.route_id = id;
  ASSERT_EQ(rt->start_run(req).status, runtime::CommandStatus::kCreated);
  ASSERT_TRUE(eventually([&] { return pub.has("storage_failed"); })) << mission(*rt);
  bool active = false;
  for (const auto& e : rt->active_events())
    if (e.row.code == "storage_failed") active = e.row.text.find("finish_run refused") != std::string::npos;
  EXPECT_TRUE(active);
  rt->shutdown();
}

TEST_F(RunSinkTest, AFullQueueDegradesTelemetryNotTheLoop) {
  storage::MemoryStore store(/*pending_capacity=*/0);  // every sample is refused
  const auto id = store.create_route("corridor", "");
  store.add_version(id, testing::teach_corridor(nav_, 8.0), {});
  Published pub;
  auto rt = make_runtime(nav_, store, clock_, pub, std::make_shared<testing::FakeWorld>());
  rt->start();
  runtime::RunRequest req;
  req.route_id = id;
  const auto started = rt->start_run(req);
  ASSERT_EQ(started.status, runtime::CommandStatus::kCreated);
  ASSERT_TRUE(eventually([&] { return pub.has("run_done"); })) << mission(*rt);  // the run went on
  EXPECT_TRUE(pub.has("samples_dropped"));
  const auto m = rt->metrics();
  EXPECT_GT(m.samples_dropped, 0u);
  EXPECT_EQ(m.samples_dropped, m.samples_enqueued);
  rt->shutdown();
  EXPECT_TRUE(store.samples(started.id).empty());
  EXPECT_GT(store.transitions(started.id).size(), 0u);  // transitions are never dropped
}

}  // namespace
}  // namespace magnav::api
