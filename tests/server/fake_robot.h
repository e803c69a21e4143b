#pragma once
// A tiny deterministic world for server tests: a straight corridor along +x with walls at
// y = +-2 m, a magnetic bz profile varying along x, a 1081-beam LIDAR, ideal wheels, and an
// optional obstacle. Not the simulator: the runtime's tests must not depend on its physics.
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <cmath>
#include <memory>
#include <optional>

#include "nav/teach_recorder.h"
#include "server/drivers/robot_driver.h"
#include "server/runtime/runtime.h"

namespace magnav::testing {

struct FakeWorld {
  std::atomic<bool> obstacle{false};  // a pole 0.6 m ahead of the robot while true
  std::atomic<bool> fail{false};      // the driver reports a failure
  std::atomic<bool> compass_clockwise{false};  // theta_y = -heading (an upside-down compass)
  std::atomic<double> teach_omega_radps{0.0};  // the teach pilot turns at this rate (0: straight)
  std::atomic<bool> collided{false};  // ground truth says the robot touched something
  // A gate the loop thread waits at inside the driver's cycle while closed: a stalled loop.
  std::mutex gate_mutex;
  std::condition_variable gate_cv;
  bool gate_closed = false;   // gate_mutex
  bool loop_at_gate = false;  // gate_mutex
  void pass_gate() {
    std::unique_lock lock(gate_mutex);
    if (!gate_closed) return;
    loop_at_gate = true;
    gate_cv.notify_all();
    gate_cv.wait(lock, [this] { return !gate_closed; });
    loop_at_gate = false;
  }
  void close_gate_and_wait_for_loop() {
    std::unique_lock lock(gate_mutex);
    gate_closed = true;
    gate_cv.wait(lock, [this] { return loop_at_gate; });
  }
  void open_gate() {
    {
      std::lock_guard lock(gate_mutex);
      gate_closed = false;
    }
    gate_cv.notify_all();
  }
};

class FakeRobot final : public drivers::RobotDriver {
 public:
  explicit FakeRobot(std::shared_ptr<FakeWorld> world, double y0 = 0.0) : world_(std::move(world)) {
    pose_.y_m = y0;
    scan_.angle_min_rad = -135.0 * M_PI / 180.0;
    scan_.angle_increment_rad = 0.25 * M_PI / 180.0;
    scan_.range_min_m = 0.05;
    scan_.range_max_m = 30.0;
    scan_.ranges_m.assign(1081, 0.f);
    scan_.valid.assign(1081, 1);
  }
  static double bz(double x) { return 0.40 + 0.05 * std::sin(x / 1.3) + 0.03 * std::sin(x / 0.37 + 1.0); }

  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override {
    world_->pass_gate();
    if (world_->fail) return false;
    const double dt = period_s();
    const double wb = 0.5;
    const double dl = (cmd.v_mps - cmd.omega_radps * wb / 2) * dt;
    const double dr = (cmd.v_mps + cmd.omega_radps * wb / 2) * dt;
    const double ds = (dl + dr) / 2, dth = (dr - dl) / wb;
    pose_.x_m += ds * std::cos(pose_.theta_rad + dth / 2);
    pose_.y_m += ds * std::sin(pose_.theta_rad + dth / 2);
    pose_.theta_rad += dth;
    t_ += dt;
    odo_ = {t_, dl, dr};
    mag_ = {t_, bz(pose_.x_m), world_->compass_clockwise ? -pose_.theta_rad : pose_.theta_rad};
    scan_.stamp_s = t_;
    for (int i = 0; i < 1081; ++i) {
      const double a = pose_.theta_rad + scan_.angle_min_rad + i * scan_.angle_increment_rad;
      const double s = std::sin(a);
      double r = 30.0;
      if (s > 1e-6) r = std::min(r, (2.0 - pose_.y_m) / s);
      if (s < -1e-6) r = std::min(r, (-2.0 - pose_.y_m) / s);
      if (world_->obstacle) {
        const double b = scan_.angle_min_rad + i * scan_.angle_increment_rad;
        if (std::abs(b) < 0.2) r = std::min(r, 0.6 / std::cos(b));
      }
      scan_.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(r);
    }
    frame->stamp_s = t_;
    frame->odometry = &odo_;
    frame->magnetometer = &mag_;
    frame->scan = &scan_;
    return true;
  }
  double time_s() const override { return t_; }
  double period_s() const override { return 0.025; }
  std::optional<drivers::GroundTruth> truth() const override {
    drivers::GroundTruth g;
    g.stamp_s = t_;
    g.pose = pose_;
    g.lateral_error_m = pose_.y_m;
    g.along_m = pose_.x_m;
    g.collided = world_->collided;
    return g;
  }
  std::string error() const override { return world_->fail ? "fake failure" : ""; }
  std::string name() const override { return "fake"; }

 private:
  std::shared_ptr<FakeWorld> world_;
  nav::Pose2 pose_;
  double t_ = 0;
  nav::OdometrySample odo_;
  nav::MagnetometerSample mag_;
  nav::LidarScan scan_;
};

// Drives straight down the corridor centre for length_m, like a careful operator.
// With world->teach_omega_radps set it drives circles instead, until stopped.
inline runtime::TeachPilot straight_pilot(double length_m, std::shared_ptr<FakeWorld> world = nullptr) {
  auto done = std::make_shared<bool>(false);
  runtime::TeachPilot p;
  p.command = [done, length_m, world](const drivers::GroundTruth& g) {
    if (world && world->teach_omega_radps != 0.0) return nav::Command{0.6, world->teach_omega_radps};
    if (g.pose.x_m >= length_m) {
      *done = true;
      return nav::Command{};
    }
    return nav::Command{0.6, -1.0 * g.pose.y_m - 2.0 * g.pose.theta_rad};
  };
  p.done = [done] { return *done; };
  return p;
}

inline runtime::RobotBackend fake_backend(std::shared_ptr<FakeWorld> world, double teach_length_m = 12.0) {
  runtime::RobotBackend b;
  b.scenario = "corridor";
  b.world_json = R"({"polylines":[[[0,2],[100,2]],[[0,-2],[100,-2]]],"circles":[],"manholes":[],"disturbed_areas":[],"desired_path":[[0,0],[100,0]]})";
  b.make_driver = [world](int, std::uint64_t) { return std::make_unique<FakeRobot>(world); };
  b.make_teach_pilot = [teach_length_m, world](std::uint64_t) {
    return std::optional<runtime::TeachPilot>(straight_pilot(teach_length_m, world));
  };
  return b;
}

// A route taught offline on the fake corridor: what an import file would carry.
inline nav::RouteMap teach_corridor(const nav::NavOptions& options, double length_m) {
  auto world = std::make_shared<FakeWorld>();
  FakeRobot robot(world);
  nav::SensorTeacher teacher(options);
  auto pilot = straight_pilot(length_m);
  nav::SensorFrame frame;
  nav::Command cmd;
  for (int i = 0; i < 100000 && !pilot.done(); ++i) {
    robot.cycle(cmd, &frame);
    (void)teacher.step(frame);
    cmd = pilot.command(*robot.truth());
  }
  return teacher.finish();
}

}  // namespace magnav::testing
