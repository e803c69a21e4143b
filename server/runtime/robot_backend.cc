#include "server/runtime/robot_backend.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "server/config/strict_json.h"
#include "server/drivers/device_io/device_io.h"
#include "server/drivers/robot/route_log_writer.h"

namespace magnav::runtime {

using config::StrictObject;
using drivers::robot::DeviceConfig;
using drivers::robot::RobotConfig;

namespace {

void read_device(StrictObject& o, DeviceConfig& d) {
  o.string("url", d.url);
  if (d.url.empty()) o.fail("url", "is required (serial:/dev/ttyACM0?baud=115200 or tcp://HOST:PORT)");
  drivers::io::DeviceUrl u;
  std::string error;
  if (!drivers::io::parse_device_url(d.url, &u, &error)) o.fail("url", error);
  o.number("stale_timeout_seconds", d.stale_timeout_s, 0.005, 10.0);
  o.number("reopen_silence_seconds", d.reopen_silence_s, 0.05, 600.0);
  double open_timeout_s = d.open_timeout_ms * 1e-3;
  o.number("open_timeout_seconds", open_timeout_s, 0.01, 10.0);
  d.open_timeout_ms = static_cast<int>(std::lround(open_timeout_s * 1000.0));
  o.number("reconnect_min_seconds", d.reconnect_min_s, 0.01, 600.0);
  o.number("reconnect_max_seconds", d.reconnect_max_s, 0.01, 3600.0);
  if (d.reconnect_max_s < d.reconnect_min_s) o.fail("reconnect_max_seconds", "must be >= reconnect_min_seconds");
  if (d.reopen_silence_s < d.stale_timeout_s) o.fail("reopen_silence_seconds", "must be >= stale_timeout_seconds");
}

}  // namespace

RobotConfig parse_robot_config(const std::string& text, const std::string& source, double control_rate_hz) {
  const nlohmann::json root = config::parse_json_text(text, source);
  RobotConfig r;
  r.control_rate_hz = control_rate_hz;
  StrictObject top(root, "", source);
  for (const char* k : {"lidar", "magnetometer", "base"})
    if (!top.has(k)) top.fail(k, "is required");
  top.string("name", r.name);
  std::string description;
  top.string("description", description);
  {
    StrictObject o = top.child("lidar");
    read_device(o, r.lidar);
    o.number("forward_offset_meters", r.lidar_forward_offset_m, -5.0, 5.0);
    o.degrees_as_radians("yaw_degrees", r.lidar_yaw_rad, -180.0, 180.0);
    o.integer("start_step", r.lidar_start_step, -1, 100000);
    o.integer("end_step", r.lidar_end_step, -1, 100000);
    o.integer("cluster", r.lidar_cluster, 1, 99);
    o.integer("tm_syncs", r.lidar_tm_syncs, 0, 50);
    o.boolean("paces_control_loop", r.lidar_paces_loop);
    if (r.lidar_start_step >= 0 && r.lidar_end_step >= 0 && r.lidar_end_step < r.lidar_start_step)
      o.fail("end_step", "must be >= start_step");
    o.finish();
  }
  {
    StrictObject o = top.child("magnetometer");
    read_device(o, r.magnetometer);
    o.number("forward_offset_meters", r.magnetometer_forward_offset_m, -5.0, 5.0);
    o.degrees_as_radians("yaw_degrees", r.magnetometer_yaw_rad, -180.0, 180.0);
    o.number("rate_hz", r.magnetometer_rate_hz, 1.0, 1000.0);
    o.number("max_accel_deviation_g", r.magnetometer_max_accel_deviation_g, 0.0, 1.0);
    o.finish();
  }
  {
    StrictObject o = top.child("base");
    read_device(o, r.base);
    o.number("wheel_radius_left_meters", r.wheels.wheel_radius_left_m, 0.005, 2.0);
    o.number("wheel_radius_right_meters", r.wheels.wheel_radius_right_m, 0.005, 2.0);
    o.number("ticks_per_revolution_left", r.wheels.ticks_per_rev_left, 1.0, 1e7);
    o.number("ticks_per_revolution_right", r.wheels.ticks_per_rev_right, 1.0, 1e7);
    o.number("track_meters", r.track_m, 0.05, 5.0);
    o.finish();
  }
  top.finish();
  return r;
}

RobotConfig load_robot_file(const std::string& path, double control_rate_hz) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw config::ConfigError(path + ": cannot open the robot file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_robot_config(ss.str(), path, control_rate_hz);
}

std::optional<std::string> check_robot_against_nav(const RobotConfig& r, const nav::NavOptions& nav) {
  char b[256];
  if (std::abs(r.lidar_forward_offset_m - nav.lidar_forward_offset_meters) > 1e-6) {
    std::snprintf(b, sizeof b,
                  "lidar.forward_offset_meters %.3f differs from nav.lidar_forward_offset_meters %.3f (the core "
                  "places the scan with the latter)",
                  r.lidar_forward_offset_m, nav.lidar_forward_offset_meters);
    return std::string(b);
  }
  if (std::abs(r.track_m - nav.wheel_base_meters) > 1e-6) {
    std::snprintf(b, sizeof b,
                  "base.track_meters %.3f differs from nav.wheel_base_meters %.3f (the core turns odometry into "
                  "heading with the latter)",
                  r.track_m, nav.wheel_base_meters);
    return std::string(b);
  }
  if (nav.expected_beam_count > 0 && r.lidar_start_step >= 0 && r.lidar_end_step >= 0) {
    const int beams = (r.lidar_end_step - r.lidar_start_step) / r.lidar_cluster + 1;
    if (beams != nav.expected_beam_count) {
      std::snprintf(b, sizeof b, "the LIDAR steps %d..%d cluster %d give %d beams; nav.expected_beam_count is %d",
                    r.lidar_start_step, r.lidar_end_step, r.lidar_cluster, beams, nav.expected_beam_count);
      return std::string(b);
    }
  }
  // Each sensor must come well within the core's timeout, or its navigators are never eligible.
  const double period = 1.0 / r.control_rate_hz;
  if (nav.arbiter.odometry_timeout_seconds < 2 * period)
    return "nav.arbiter.odometry_timeout_seconds is shorter than two control periods";
  if (1.0 / r.magnetometer_rate_hz > nav.arbiter.magnetometer_timeout_seconds)
    return "magnetometer.rate_hz is too low for nav.arbiter.magnetometer_timeout_seconds";
  return std::nullopt;
}

namespace {

// Every make_driver hands out this view of the one robot.
class RobotView : public drivers::RobotDriver {
 public:
  explicit RobotView(std::shared_ptr<drivers::RobotDriver> r) : r_(std::move(r)) {}
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override { return r_->cycle(cmd, frame); }
  double time_s() const override { return r_->time_s(); }
  double period_s() const override { return r_->period_s(); }
  std::string error() const override { return r_->error(); }
  std::string name() const override { return r_->name(); }
  std::vector<drivers::DeviceState> devices() const override { return r_->devices(); }
  bool input_paced() const override { return r_->input_paced(); }
  bool wait_input(double timeout_s, int wake_fd) override { return r_->wait_input(timeout_s, wake_fd); }
  void send_command(const nav::Command& cmd) override { r_->send_command(cmd); }

 private:
  std::shared_ptr<drivers::RobotDriver> r_;
};

// The robot with every frame also written to a route log.
class RecordingRobot : public drivers::RobotDriver {
 public:
  RecordingRobot(std::unique_ptr<drivers::robot::RealRobot> r, std::unique_ptr<drivers::robot::RouteLogWriter> w)
      : r_(std::move(r)), w_(std::move(w)) {}
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override {
    const bool ok = r_->cycle(cmd, frame);
    if (ok && w_) w_->step(*frame);
    return ok;
  }
  double time_s() const override { return r_->time_s(); }
  double period_s() const override { return r_->period_s(); }
  std::string error() const override { return r_->error(); }
  std::string name() const override { return r_->name(); }
  std::vector<drivers::DeviceState> devices() const override {
    auto d = r_->devices();
    if (w_ && !w_->ok())
      for (auto& s : d) s.last_error = s.last_error.empty() ? w_->error() : s.last_error;
    return d;
  }
  bool input_paced() const override { return r_->input_paced(); }
  bool wait_input(double timeout_s, int wake_fd) override { return r_->wait_input(timeout_s, wake_fd); }
  void send_command(const nav::Command& cmd) override { r_->send_command(cmd); }

 private:
  std::unique_ptr<drivers::robot::RealRobot> r_;
  std::unique_ptr<drivers::robot::RouteLogWriter> w_;
};

}  // namespace

std::optional<RobotBackend> make_recording_robot_backend(const RobotConfig& robot, const nav::NavOptions& nav,
                                                         const std::string& record_path, std::string* error) {
  std::unique_ptr<drivers::robot::RouteLogWriter> writer;
  if (!record_path.empty()) {
    writer = std::make_unique<drivers::robot::RouteLogWriter>(record_path, "real robot " + robot.name, nav);
    if (!writer->ok()) {
      *error = writer->error();
      return std::nullopt;
    }
  }
  auto clock = [] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  };
  auto real = std::make_unique<drivers::robot::RealRobot>(robot, clock, drivers::robot::default_opener());
  return make_robot_backend(std::make_shared<RecordingRobot>(std::move(real), std::move(writer)), robot.name);
}

RobotBackend make_robot_backend(const RobotConfig& robot, drivers::robot::Opener opener,
                                drivers::robot::HostClock clock) {
  if (!clock) {
    clock = [] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    };
  }
  return make_robot_backend(std::make_shared<drivers::robot::RealRobot>(robot, std::move(clock), std::move(opener)),
                            robot.name);
}

RobotBackend make_robot_backend(std::shared_ptr<drivers::RobotDriver> real, const std::string& name) {
  RobotBackend b;
  b.scenario = "robot:" + name;
  b.world_json = "null";
  b.make_driver = [real](int, std::uint64_t) -> std::unique_ptr<drivers::RobotDriver> {
    return std::make_unique<RobotView>(real);
  };
  // No teach pilot (an operator teleoperates from the dashboard) and no repeat preparation (the
  // operator puts the robot at the route's start).
  return b;
}

}  // namespace magnav::runtime
