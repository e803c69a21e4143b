// serve --robot: the robot file (strict, checked against the nav options), the sample
// config/robots/paper_robot.json, and the runtime with a real-robot backend: devices in the
// snapshot and the state message, device_fault events when a device falls silent and recovers.
#include <gtest/gtest.h>

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <condition_variable>
#include <future>

#include "server/storage/memory_store.h"
#include "server/api/state_json.h"
#include "server/config/config.h"
#include "server/config/strict_json.h"
#include "server/runtime/robot_backend.h"
#include "tests/drivers/scripted_devices.h"

namespace magnav::test {
namespace {

using drivers::robot::RobotConfig;

const char* kGood = R"({
  "name": "r1",
  "lidar": {"url": "tcp://192.168.0.10:10940", "forward_offset_meters": 0.0, "yaw_degrees": 90,
            "start_step": 0, "end_step": 1080},
  "magnetometer": {"url": "serial:/dev/ttyACM1?baud=115200", "yaw_degrees": -90, "rate_hz": 50},
  "base": {"url": "serial:/dev/ttyUSB0", "wheel_radius_left_meters": 0.1, "wheel_radius_right_meters": 0.101,
           "ticks_per_revolution_left": 4096, "ticks_per_revolution_right": 4096, "track_meters": 0.5,
           "stale_timeout_seconds": 0.1, "open_timeout_seconds": 0.2}
})";

std::string error_of(const std::string& text) {
  try {
    (void)runtime::parse_robot_config(text, "r.json", 40);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(RobotFile, ParsesUnitsAndMounting) {
  const RobotConfig r = runtime::parse_robot_config(kGood, "r.json", 40);
  EXPECT_EQ(r.name, "r1");
  EXPECT_EQ(r.lidar.url, "tcp://192.168.0.10:10940");
  EXPECT_NEAR(r.lidar_yaw_rad, M_PI / 2, 1e-12);
  EXPECT_NEAR(r.magnetometer_yaw_rad, -M_PI / 2, 1e-12);
  EXPECT_EQ(r.magnetometer_rate_hz, 50);
  EXPECT_EQ(r.wheels.wheel_radius_right_m, 0.101);
  EXPECT_EQ(r.base.open_timeout_ms, 200);
  EXPECT_EQ(r.base.stale_timeout_s, 0.1);
  EXPECT_EQ(r.control_rate_hz, 40);
}

TEST(RobotFile, BadFilesNameTheKey) {
  std::string t = kGood;
  EXPECT_NE(error_of(std::string(kGood).replace(t.find("\"yaw_degrees\": 90"), 17, "\"yaw_deg\": 90")).find("lidar.yaw_deg"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kGood).replace(t.find("tcp://192.168.0.10:10940"), 24, "udp://x")).find("lidar.url"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kGood).replace(t.find("\"track_meters\": 0.5"), 19, "\"track_meters\": -1")).find("base.track_meters"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x", "lidar": {"url": "tcp://a:1"}, "base": {"url": "tcp://b:2"}})").find("magnetometer"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kGood).replace(t.find("\"name\""), 0, "\"wheels\": 2, ")).find("wheels"), std::string::npos);
}

TEST(RobotFile, CheckedAgainstTheNavOptions) {
  RobotConfig r = runtime::parse_robot_config(kGood, "r.json", 40);
  nav::NavOptions nav;
  nav.wheel_base_meters = 0.5;
  nav.expected_beam_count = 1081;
  EXPECT_EQ(runtime::check_robot_against_nav(r, nav), std::nullopt);
  nav.lidar_forward_offset_meters = 0.2;
  EXPECT_NE(runtime::check_robot_against_nav(r, nav).value_or("").find("lidar.forward_offset_meters"), std::string::npos);
  nav.lidar_forward_offset_meters = 0;
  nav.wheel_base_meters = 0.45;
  EXPECT_NE(runtime::check_robot_against_nav(r, nav).value_or("").find("base.track_meters"), std::string::npos);
  nav.wheel_base_meters = 0.5;
  r.lidar_cluster = 2;
  EXPECT_NE(runtime::check_robot_against_nav(r, nav).value_or("").find("541 beams"), std::string::npos);
}

TEST(RobotFile, ThePaperRobotFitsTheShippedConfig) {
  const config::Config cfg = config::load_config_file(MAGNAV_SOURCE_DIR "/config/magnav.json");
  const RobotConfig r = runtime::load_robot_file(MAGNAV_SOURCE_DIR "/config/robots/paper_robot.json",
                                                 cfg.server.control_rate_hz);
  EXPECT_EQ(r.name, "paper_robot");
  EXPECT_EQ(runtime::check_robot_against_nav(r, cfg.nav), std::nullopt);
  EXPECT_EQ(r.lidar.url, "serial:/dev/ttyACM0?baud=115200");
}

// A RealRobot whose scripted devices are fed on the loop thread before each cycle; the LIDAR
// falls silent for cycles [40, 60). At cycle 100 it lets the test look.
class FeedingRobot : public drivers::RobotDriver {
 public:
  FeedingRobot() {
    FakeBaseOptions bo;
    bo.track_mm = 500;
    base_ = std::make_unique<FakeBase>(bo);
    cfg_.name = "fed";
    cfg_.lidar.url = "tcp://lidar:10940";
    cfg_.magnetometer.url = "serial:/dev/mag";
    cfg_.base.url = "serial:/dev/base";
    cfg_.lidar_tm_syncs = 1;
    cfg_.lidar.reopen_silence_s = 5;
    devices_.handshake = [this](const std::string& url) {
      if (url == cfg_.lidar.url) return urg_handshake(urg_, cfg_.lidar_tm_syncs);
      if (url == cfg_.magnetometer.url) return mip_handshake(mip_, 1000, cfg_.magnetometer_rate_hz);
      return base_->on_input(drivers::base::query_line(1));
    };
    robot_ = std::make_unique<drivers::robot::RealRobot>(cfg_, [this] { return t_; }, devices_.opener());
  }
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override {
    if (auto* l = devices_.link(cfg_.lidar.url); l && (n_ < 40 || n_ >= 60)) l->write(urg_.produce());
    if (auto* l = devices_.link(cfg_.magnetometer.url)) l->write(mip_.produce() + mip_.produce());
    if (auto* l = devices_.link(cfg_.base.url)) {
      const std::string in = l->read();
      if (!in.empty()) base_->on_input(in);
      l->write(base_->produce());
    }
    const bool ok = robot_->cycle(cmd, frame);
    t_ += 0.025;
    if (++n_ == 100) reached_.set_value();
    return ok;
  }
  double time_s() const override { return robot_->time_s(); }
  double period_s() const override { return robot_->period_s(); }
  std::string name() const override { return robot_->name(); }
  std::vector<drivers::DeviceState> devices() const override { return robot_->devices(); }
  std::future<void> reached() { return reached_.get_future(); }

 private:
  double t_ = 50;
  int n_ = 0;
  FakeUrg urg_;
  FakeMip mip_;
  std::unique_ptr<FakeBase> base_;
  drivers::robot::RobotConfig cfg_;
  ScriptedRobot devices_;
  std::unique_ptr<drivers::robot::RealRobot> robot_;
  std::promise<void> reached_;
};

TEST(RobotBackend, DevicesInTheStateAndFaultsAsEvents) {
  storage::MemoryStore store(1024);
  runtime::FakeClock clock;
  runtime::RuntimeOptions ro;
  ro.speed_factor = 1.0;
  nav::NavOptions nav;
  auto robot = std::make_shared<FeedingRobot>();
  auto reached = robot->reached();
  runtime::Runtime rt(ro, nav, store, clock, runtime::make_robot_backend(robot, "fed"));
  std::vector<runtime::Event> events;
  std::mutex m;
  rt.set_publish_hook([&](std::shared_ptr<const runtime::Snapshot> s) {
    std::lock_guard lock(m);
    for (const auto& e : s->events) events.push_back(e);
  });
  rt.start();
  ASSERT_EQ(reached.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const auto snap = rt.latest();
  rt.shutdown();
  ASSERT_TRUE(snap);
  EXPECT_EQ(snap->driver, "robot:fed");
  EXPECT_EQ(snap->scenario, "robot:fed");
  ASSERT_EQ(snap->devices.size(), 3u);
  const nlohmann::json j = api::state_json(*snap, nav);
  ASSERT_TRUE(j.contains("devices"));
  EXPECT_EQ(j["devices"][0]["name"], "lidar");
  EXPECT_EQ(j["devices"][0]["connected"], true);
  EXPECT_TRUE(j["devices"][0]["fault"].is_null());
  EXPECT_EQ(j["devices"][1]["identity"].get<std::string>().rfind("3DM-GX5-25", 0), 0u);
  std::lock_guard lock(m);
  // Connection faults at start clear at the first samples; the LIDAR's silence is raised (warning,
  // naming it) and cleared when scans return.
  bool raised = false, cleared_after = false;
  for (const auto& e : events) {
    if (e.row.code != "device_fault" || e.row.id != "device:lidar") continue;
    if (e.row.active && e.row.text.find("lidar tcp://lidar:10940: no data for more than 0.20 s") != std::string::npos) {
      EXPECT_EQ(e.row.severity, "warning");
      raised = true;
    } else if (!e.row.active && raised) {
      cleared_after = true;
    }
  }
  EXPECT_TRUE(raised);
  EXPECT_TRUE(cleared_after);
}

// An input-paced driver (issue 22) as the runtime sees it: wait_input() waits on a real eventfd
// the test signals as a device would deliver a scan; every call is logged in order.
class PacedDriver : public drivers::RobotDriver {
 public:
  PacedDriver() : input_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~PacedDriver() override { ::close(input_); }
  void deliver() {
    const std::uint64_t one = 1;
    ASSERT_EQ(::write(input_, &one, sizeof one), 8);
  }
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override {
    *frame = nav::SensorFrame{};
    log("cycle", cmd);
    return true;
  }
  bool input_paced() const override { return true; }
  bool wait_input(double timeout_s, int wake_fd) override {
    pollfd fds[2] = {{input_, POLLIN, 0}, {wake_fd, POLLIN, 0}};
    const int ms = static_cast<int>(std::max(0.0, timeout_s) * 1000.0);
    if (::poll(fds, 2, ms) <= 0 || !(fds[0].revents & POLLIN)) return false;
    std::uint64_t v = 0;
    return ::read(input_, &v, sizeof v) == 8;
  }
  void send_command(const nav::Command& cmd) override { log("send", cmd); }
  double time_s() const override { return 0; }
  double period_s() const override { return 0.025; }
  std::string name() const override { return "paced"; }
  // Waits until the log has an entry `what` with speed v after index `from`; its index.
  std::size_t await(const std::string& what, double v, std::size_t from = 0) {
    std::unique_lock lock(m_);
    std::size_t found = 0;
    cv_.wait(lock, [&] {
      for (std::size_t i = from; i < log_.size(); ++i)
        if (log_[i].first == what && log_[i].second == v) return (found = i), true;
      return false;
    });
    return found;
  }
  std::vector<std::pair<std::string, double>> entries() {
    std::lock_guard lock(m_);
    return log_;
  }

 private:
  void log(const char* what, const nav::Command& c) {
    std::lock_guard lock(m_);
    log_.emplace_back(what, c.v_mps);
    cv_.notify_all();
  }
  int input_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::pair<std::string, double>> log_;
};

TEST(RobotBackend, APacedRobotGetsItsCommandRightAfterTheCycleAndAnEstopAtOnce) {
  storage::MemoryStore store(1024);
  runtime::FakeClock clock;
  runtime::RuntimeOptions ro;
  ro.speed_factor = 1.0;
  ro.teleop_deadman_seconds = 1e9;  // the teleop stays fresh however the timeout cycles run
  nav::NavOptions nav;
  auto robot = std::make_shared<PacedDriver>();
  runtime::Runtime rt(ro, nav, store, clock, runtime::make_robot_backend(robot, "paced"));
  rt.start();
  ASSERT_TRUE(rt.teleop(0.3, 0.0, "t").ok());
  robot->deliver();  // a scan: the cycle runs on it and its command goes out after it
  const std::size_t sent = robot->await("send", 0.3);
  ASSERT_GE(sent, 1u);
  EXPECT_EQ(robot->entries()[sent - 1].first, "cycle");
  ASSERT_TRUE(rt.estop("test").ok());
  // The stop goes out when the e-stop is applied, not after the next cycle.
  const std::size_t stop = robot->await("send", 0.0, sent);
  const auto log = robot->entries();
  EXPECT_EQ(log[stop - 1].first, "send");
  EXPECT_EQ(log[stop - 1].second, 0.3);
  rt.shutdown();
}

}  // namespace
}  // namespace magnav::test
