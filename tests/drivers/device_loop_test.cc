// The end-to-end loop without hardware (issue 22, item 8): the simulator's world produces the
// device bytes (SCIP 2.0 scans from the simulated LIDAR, MIP 0x80 packets from the simulated
// magnetometer, base-link telemetry from the simulated wheels), the real drivers (RealRobot and
// its three sessions) parse them into the frame the navigation core steps on, and the core's
// command goes back as a base-link V line that the harness parses and checks against what the
// simulated base applies. A repeat stretch of `small` through this device path is compared with
// the simulator's direct path on the same seed.
//
// Only sensor readings cross into bytes: the simulator's frame (never its truth) is encoded;
// truth is read for the comparison only.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "nav/navigation_core.h"
#include "server/config/config.h"
#include "server/drivers/hokuyo/scip_encoder.h"
#include "server/drivers/replay/route_replay.h"
#include "server/drivers/robot/route_log_writer.h"
#include "server/drivers/sim/simulator.h"
#include "tests/drivers/scripted_devices.h"

namespace magnav::test {
namespace {

namespace hokuyo = drivers::hokuyo;
namespace ms = drivers::microstrain;
namespace base = drivers::base;

constexpr double kWheelRadius = 0.1;
constexpr double kTicksPerRev = 1 << 20;  // fine ticks: quantisation far below the sim's noise
const char* kLidar = "tcp://sim-lidar:10940";
const char* kMag = "serial:/dev/sim-mag";
const char* kBase = "serial:/dev/sim-base";

// The simulated robot behind three device links.
class SimDevices {
 public:
  SimDevices(std::shared_ptr<const sim::Scenario> sc, const sim::SimOptions& so, const nav::NavOptions& nav)
      : sim_(std::move(sc), so), nav_(nav) {
    FakeUrgOptions uo;
    uo.dmax = 30000;  // the simulated UTM-30LX's range_max
    urg_ = std::make_unique<FakeUrg>(uo);
    devices_.handshake = [this](const std::string& url) -> std::string {
      if (url == kLidar) return urg_handshake(*urg_, 1);
      if (url == kMag) return mip_handshake(mip_, 1000, 100);
      return base::frame_line("I,1,sim-base," + std::to_string(static_cast<long>(kTicksPerRev)) + "," +
                              std::to_string(static_cast<long>(kTicksPerRev)) + "," +
                              std::to_string(std::lround(nav_.wheel_base_meters * 1000)));
    };
    drivers::robot::RobotConfig c;
    c.name = "sim";
    c.lidar.url = kLidar;
    c.magnetometer.url = kMag;
    c.base.url = kBase;
    c.lidar_tm_syncs = 1;
    c.wheels = {kWheelRadius, kWheelRadius, kTicksPerRev, kTicksPerRev};
    c.track_m = nav.wheel_base_meters;
    c.lidar_forward_offset_m = nav.lidar_forward_offset_meters;
    c.base.stale_timeout_s = 0.1;
    robot_ = std::make_unique<drivers::robot::RealRobot>(c, [this] { return host_t_; }, devices_.opener());
    md_echo_ = hokuyo::md_command(0, 1080, 1, 0, 0);
    md_echo_.pop_back();
  }

  sim::Simulator& sim() { return sim_; }
  drivers::robot::RealRobot& robot() { return *robot_; }

  // Opens the devices (handshakes) and sends the base's reference telemetry, without a sim step.
  void connect() {
    host_t_ = sim_.time_s();
    sensor_epoch_s_ = host_t_;
    nav::SensorFrame f;
    robot_->cycle({}, &f);
    write_telemetry();
    robot_->cycle({}, &f);
    (void)devices_.link(kBase)->read();
  }

  // One control period through the devices: the simulated base applies the command the
  // supervisor sends; the sensors' readings go out as device bytes; RealRobot reads them.
  void cycle(const nav::Command& cmd, nav::SensorFrame* out) {
    const nav::Command applied{std::round(cmd.v_mps * 1000) / 1000, std::round(cmd.omega_radps * 1000) / 1000};
    nav::SensorFrame sf;
    ASSERT_TRUE(sim_.cycle(applied, &sf));
    host_t_ = sim_.time_s();
    if (sf.odometry) {
      ticks_left_ += sf.odometry->delta_left_m / (2 * M_PI * kWheelRadius) * kTicksPerRev;
      ticks_right_ += sf.odometry->delta_right_m / (2 * M_PI * kWheelRadius) * kTicksPerRev;
      write_telemetry();
    }
    if (sf.magnetometer) {
      ms::ImuData d;
      d.accel_g = std::array<double, 3>{0.0, 0.0, -1.0};  // level, at rest in the vertical
      const double h = 0.3, th = sf.magnetometer->theta_y_rad;
      d.mag_gauss = std::array<double, 3>{h * std::cos(th), h * std::sin(th), -sf.magnetometer->bz_gauss};
      d.internal_ticks = static_cast<std::uint32_t>(++mag_count_);
      devices_.link(kMag)->write(as_string(ms::build_imu_packet(d)));
    }
    if (sf.scan) {
      const nav::LidarScan& s = *sf.scan;
      values_.resize(s.ranges_m.size());
      for (std::size_t i = 0; i < s.ranges_m.size(); ++i)
        values_[i] = s.valid[i] ? static_cast<std::uint32_t>(std::lround(s.ranges_m[i] * 1000.0)) : 0u;
      const double sensor_ms = 1000.0 + (s.stamp_s - sensor_epoch_s_) * 1000.0;  // the fake's TM1 said 1000
      const auto ts = static_cast<std::uint32_t>(std::llround(sensor_ms)) & 0xFFFFFFu;
      std::string bytes;
      hokuyo::scip_scan_response(md_echo_, "99", ts, values_, 3, &bytes);
      devices_.link(kLidar)->write(bytes);
    }
    robot_->cycle(cmd, out);
    // The command went out as a V line: what the simulated base applied.
    const std::string sent = devices_.link(kBase)->read();
    unsigned seq = 0;
    int v_mm = 0, w_mrad = 0;
    const auto v = sent.rfind("V,");
    ASSERT_NE(v, std::string::npos) << sent;
    ASSERT_EQ(std::sscanf(sent.c_str() + v, "V,%u,%d,%d*", &seq, &v_mm, &w_mrad), 3) << sent;
    EXPECT_NEAR(v_mm * 1e-3, applied.v_mps, 1e-9);
    EXPECT_NEAR(w_mrad * 1e-3, applied.omega_radps, 1e-9);
    last_seq_ = seq;
  }

 private:
  void write_telemetry() {
    const auto l = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::int64_t>(std::floor(ticks_left_))));
    const auto r = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::int64_t>(std::floor(ticks_right_))));
    const auto us = static_cast<std::uint32_t>(std::llround(sim_.time_s() * 1e6));
    devices_.link(kBase)->write(base::frame_line("T," + std::to_string(us) + "," + std::to_string(l) + "," +
                                                 std::to_string(r) + "," + std::to_string(last_seq_) + ",0"));
  }

  sim::Simulator sim_;
  nav::NavOptions nav_;
  std::unique_ptr<FakeUrg> urg_;
  FakeMip mip_;
  ScriptedRobot devices_;
  std::unique_ptr<drivers::robot::RealRobot> robot_;
  std::string md_echo_;
  std::vector<std::uint32_t> values_;
  double host_t_ = 0, sensor_epoch_s_ = 0;
  double ticks_left_ = 0, ticks_right_ = 0;
  std::uint64_t mag_count_ = 0;
  unsigned last_seq_ = 0;
};

struct Stretch {
  double mean_abs_lateral_m = 0;
  double max_abs_lateral_m = 0;
  double along_m = 0;
  int cycles = 0;
  bool done = false;
  std::array<int, nav::kNavigatorCount> winner_cycles{};
};

// A scenario taught on the direct path, and how to repeat it.
struct Taught {
  std::string scenario;
  nav::NavOptions nav;
  std::shared_ptr<const sim::Scenario> sc;
  sim::TeachResult taught;
  std::shared_ptr<const nav::RouteMap> map;
  sim::SimOptions so;
};

// Repeats the taught route for at most `cycles` (to the route end when it comes first), on the
// direct path or through the devices (then recorded to `record` when it is not empty).
Stretch repeat(const Taught& t, int cycles, bool devices, const std::string& record) {
  Stretch st;
  std::unique_ptr<SimDevices> dev;
  std::unique_ptr<sim::Simulator> direct;
  if (devices) dev = std::make_unique<SimDevices>(t.sc, t.so, t.nav);
  else direct = std::make_unique<sim::Simulator>(t.sc, t.so);
  sim::Simulator& sim = devices ? dev->sim() : *direct;
  sim.set_reference_trajectory(t.taught.true_trajectory);
  if (devices) dev->connect();
  std::unique_ptr<drivers::robot::RouteLogWriter> writer;
  if (devices && !record.empty()) {
    writer = std::make_unique<drivers::robot::RouteLogWriter>(record, "device loop on " + t.scenario, t.nav);
    EXPECT_TRUE(writer->ok()) << writer->error();
  }
  nav::NavigationCore core(t.nav);
  EXPECT_EQ(core.set_route(t.map), std::nullopt);
  core.set_method(nav::Method::kDcs);
  core.start(sim.time_s());
  nav::Command cmd;
  nav::SensorFrame frame;
  double sum = 0;
  bool done = false;
  for (int i = 0; i < cycles; ++i) {
    if (devices) {
      dev->cycle(cmd, &frame);
      if (::testing::Test::HasFatalFailure()) return st;
    } else {
      EXPECT_TRUE(sim.cycle(cmd, &frame));
    }
    const nav::Telemetry& tel = core.step(frame);
    if (writer) writer->step(frame);
    cmd = tel.command;
    const auto truth = sim.truth();
    if (truth && std::isfinite(truth->lateral_error_m)) {
      sum += std::abs(truth->lateral_error_m);
      st.max_abs_lateral_m = std::max(st.max_abs_lateral_m, std::abs(truth->lateral_error_m));
      st.along_m = truth->along_m;
    }
    if (tel.winner < nav::kNavigatorCount) ++st.winner_cycles[tel.winner];
    ++st.cycles;
    if (tel.done || tel.stop == nav::StopReason::kRouteEnd) {
      done = true;
      break;
    }
  }
  st.done = done;
  st.mean_abs_lateral_m = sum / std::max(1, st.cycles);
  return st;
}

void print_stretch(const std::string& scenario, const char* path, const Stretch& s) {
  std::printf("%s %s: %d cycles, along %.2f m, mean |lateral| %.4f m, max %.4f m, winners o/g/m/n %d/%d/%d/%d\n",
              scenario.c_str(), path, s.cycles, s.along_m, s.mean_abs_lateral_m, s.max_abs_lateral_m,
              s.winner_cycles[0], s.winner_cycles[1], s.winner_cycles[2], s.winner_cycles[3]);
}

// Teaches `scenario` on the direct path, then repeats it for at most max_cycles (to the route end
// when it comes first) on the direct path and through the devices, same seeds.
void compare_paths(const std::string& scenario, int max_cycles, bool whole_route, const std::string& record = "") {
  const config::Config cfg = config::load_config_file(MAGNAV_SOURCE_DIR "/config/magnav.json");
  Taught t;
  t.scenario = scenario;
  t.nav = cfg.nav;
  t.sc = sim::load_scenario_file(MAGNAV_SOURCE_DIR "/config/scenarios/" + scenario + ".json");
  const sim::ScenarioInfo info = sim::scenario_info(*t.sc);
  ASSERT_EQ(sim::check_against_nav(info, t.nav), std::nullopt);
  t.taught = sim::run_teach(t.sc, t.nav, 1);
  ASSERT_EQ(t.taught.error, "");
  t.map = std::make_shared<const nav::RouteMap>(t.taught.map);
  t.so.day = info.repeat_day;
  t.so.seed = 77;
  t.so.control_rate_hz = cfg.server.control_rate_hz;
  const Stretch direct = repeat(t, max_cycles, false, record);
  const Stretch device = repeat(t, max_cycles, true, record);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  print_stretch(scenario, "direct", direct);
  print_stretch(scenario, "device", device);
  EXPECT_GT(direct.along_m, 5.0);
  EXPECT_EQ(device.done, direct.done);
  if (whole_route) {
    EXPECT_TRUE(device.done);
  }
  EXPECT_NEAR(device.along_m, direct.along_m, 0.3);
  EXPECT_NEAR(device.mean_abs_lateral_m, direct.mean_abs_lateral_m, 0.01);
  // The fused navigators drive through the devices too (not only odometry).
  const int fused = device.winner_cycles[1] + device.winner_cycles[2] + device.winner_cycles[3];
  EXPECT_GT(fused, device.cycles / 2);
}

TEST(DeviceLoop, ARepeatThroughTheDevicesDrivesLikeTheDirectPath) {
  const std::string log = ::testing::TempDir() + "device_loop_small_" + std::to_string(::getpid()) + ".csv";
  compare_paths("small", 1200, false, log);  // 30 s of repeat
  // The device path's session as a route log v1: it loads, and teaches a map as a replay would.
  auto loaded = replay::load_route_log(log);
  ASSERT_TRUE(loaded) << loaded.error();
  EXPECT_GT(loaded.value().rows.size(), 1000u);
  EXPECT_GT(loaded.value().rows.back().odom_m, 15.0);
  auto map = replay::teach_route_map(loaded.value());
  ASSERT_TRUE(map) << map.error();
  EXPECT_GT(map.value().length_m(), 15.0);
  std::remove(log.c_str());
}

// The whole route of a scenario (MAGNAV_DEVICE_LOOP_SCENARIO=campus): too long for every test
// run; the figures go to the closing note.
TEST(DeviceLoop, AWholeRouteWhenAsked) {
  const char* name = std::getenv("MAGNAV_DEVICE_LOOP_SCENARIO");
  if (!name || !*name) GTEST_SKIP() << "set MAGNAV_DEVICE_LOOP_SCENARIO=campus to run a whole route";
  compare_paths(name, 400000, true);
}

}  // namespace
}  // namespace magnav::test
