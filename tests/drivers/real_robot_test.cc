// RealRobot (server/drivers/robot): the three device sessions combined into one SensorFrame per
// cycle, against scripted devices on socketpairs (scripted_devices.h): the test writes what each
// cycle should see, the clock is the test's. Faults: a stale sensor, a stale base (the driver
// commands a stop), a disconnect with reopening by backoff, garbage on every line.
#include <gtest/gtest.h>

#include <sys/eventfd.h>
#include <unistd.h>

#include <cmath>

#include "server/drivers/base/base_link.h"
#include "tests/drivers/scripted_devices.h"

namespace magnav::test {
namespace {

using drivers::DeviceState;
using drivers::robot::RealRobot;
using drivers::robot::RobotConfig;

const char* kLidar = "tcp://lidar:10940";
const char* kMag = "serial:/dev/mag?baud=115200";
const char* kBase = "serial:/dev/base?baud=115200";

struct Fixture {
  double t = 100.0;
  FakeUrgOptions urg_options;
  std::unique_ptr<FakeUrg> urg = std::make_unique<FakeUrg>();
  std::unique_ptr<FakeMip> mip = std::make_unique<FakeMip>();
  std::unique_ptr<FakeBase> base;
  ScriptedRobot devices;
  RobotConfig cfg;
  std::unique_ptr<RealRobot> robot;
  nav::SensorFrame frame;

  Fixture() {
    FakeBaseOptions bo;
    bo.wheel_radius_m = 0.1;
    bo.ticks_per_rev = 4096;
    bo.track_mm = 500;
    base = std::make_unique<FakeBase>(bo);
    cfg.name = "test";
    cfg.lidar.url = kLidar;
    cfg.magnetometer.url = kMag;
    cfg.base.url = kBase;
    cfg.lidar_tm_syncs = 2;
    cfg.base.stale_timeout_s = 0.1;
    cfg.lidar.stale_timeout_s = 0.2;
    cfg.magnetometer.stale_timeout_s = 0.25;
    cfg.wheels = {0.1, 0.1, 4096, 4096};
    cfg.track_m = 0.5;
    devices.handshake = [this](const std::string& url) {
      if (url == kLidar) return urg_handshake(*urg, cfg.lidar_tm_syncs);
      if (url == kMag) return mip_handshake(*mip, 1000, cfg.magnetometer_rate_hz);
      return base->on_input(drivers::base::query_line(1));
    };
    robot = std::make_unique<RealRobot>(cfg, [this] { return t; }, devices.opener());
  }
  ScriptedLink* link(const char* url) { return devices.link(url); }
  // One control cycle: what the devices send in 25 ms, the host's commands to the base.
  void cycle(const nav::Command& cmd, bool scan = true, bool mag = true, bool telemetry = true) {
    if (auto* l = link(kLidar); l && l->plugged() && scan) l->write(urg->produce());
    if (auto* l = link(kMag); l && l->plugged() && mag) {
      l->write(mip->produce());
      l->write(mip->produce());
    }
    if (auto* l = link(kBase); l && l->plugged()) {
      base_input += l->read();
      if (!base_input.empty()) base->on_input(base_input);
      if (telemetry) l->write(base->produce());
      base_input.clear();
    }
    ASSERT_TRUE(robot->cycle(cmd, &frame));
    t += 0.025;
    if (auto* l = link(kBase); l && l->plugged()) base_input += l->read();
  }
  DeviceState state(const std::string& name) const {
    for (const auto& d : robot->devices())
      if (d.name == name) return d;
    return {};
  }
  std::string base_input;
};

TEST(RealRobot, CombinesTheThreeDevicesIntoOneFramePerCycle) {
  Fixture f;
  f.cycle({});  // opens all three (handshakes waiting); the links exist from now on
  EXPECT_EQ(f.devices.opens[kLidar], 1);
  EXPECT_EQ(f.devices.opens[kMag], 1);
  EXPECT_EQ(f.devices.opens[kBase], 1);
  for (const char* n : {"lidar", "magnetometer", "base"}) EXPECT_TRUE(f.state(n).connected) << n << ": " << f.state(n).last_error;
  double travelled = 0;
  for (int i = 0; i < 80; ++i) {
    f.cycle({0.5, 0.0});
    ASSERT_NE(f.frame.scan, nullptr) << i;
    ASSERT_NE(f.frame.magnetometer, nullptr) << i;
    EXPECT_EQ(f.frame.stamp_s, f.t - 0.025);
    EXPECT_EQ(f.frame.scan->ranges_m.size(), 1081u);
    EXPECT_NEAR(f.frame.scan->angle_min_rad, -135.0 * M_PI / 180.0, 1e-9);
    // The fake's beam 3 of every 7 is an error code below DMIN: invalid.
    EXPECT_EQ(f.frame.scan->valid[3], 0);
    EXPECT_EQ(f.frame.scan->valid[4], 1);
    EXPECT_NEAR(f.frame.scan->ranges_m[4], FakeUrg::range_mm(1, static_cast<std::uint64_t>(i), 4, f.urg->options()) * 1e-3, 1e-6);
    // fake_mip_sample(k): heading 0.01 k counter-clockwise, bz = -m_z = -0.35 G (field down).
    EXPECT_NEAR(f.frame.magnetometer->bz_gauss, -0.35, 1e-6);
    const double heading = 0.01 * static_cast<double>(2 * i + 1);
    EXPECT_NEAR(std::remainder(f.frame.magnetometer->theta_y_rad - heading, 2 * M_PI), 0.0, 1e-5);
    if (i > 0) {  // the first telemetry is the reference
      ASSERT_NE(f.frame.odometry, nullptr) << i;
      travelled += 0.5 * (f.frame.odometry->delta_left_m + f.frame.odometry->delta_right_m);
    }
  }
  // 0.5 m/s on the base's 20 ms telemetry period for about 78 lines (the first commands land
  // after the first lines: a few periods less); ticks quantise to 0.15 mm.
  EXPECT_GT(travelled, 0.5 * 0.020 * 74);
  EXPECT_LT(travelled, 0.5 * 0.020 * 80);
  const DeviceState l = f.state("lidar");
  EXPECT_FALSE(l.stale);
  EXPECT_EQ(l.rate_hz, 40);  // one scan per 25 ms cycle, over the last second
  EXPECT_NE(l.identity.find("UTM-30LX"), std::string::npos);
  EXPECT_TRUE(std::isfinite(l.clock_offset_s));
  EXPECT_EQ(f.state("magnetometer").rate_hz, 80);
  EXPECT_NE(f.state("magnetometer").identity.find("3DM-GX5-25"), std::string::npos);
  EXPECT_EQ(f.state("base").identity, "fake-base (protocol 1)");
  for (const char* n : {"lidar", "magnetometer", "base"}) EXPECT_EQ(f.state(n).fault, "") << n;
}

TEST(RealRobot, LidarMountingYawTurnsTheBeams) {
  Fixture f;
  f.cfg.lidar_yaw_rad = 0.1;
  f.cfg.magnetometer_yaw_rad = 0.2;
  f.robot = std::make_unique<RealRobot>(f.cfg, [&f] { return f.t; }, f.devices.opener());
  f.cycle({});
  f.cycle({});
  ASSERT_NE(f.frame.scan, nullptr);
  EXPECT_NEAR(f.frame.scan->angle_min_rad, -135.0 * M_PI / 180.0 + 0.1, 1e-9);
  ASSERT_NE(f.frame.magnetometer, nullptr);
  EXPECT_NEAR(f.frame.magnetometer->theta_y_rad, 0.01 * 1 - 0.2, 1e-5);
}

TEST(RealRobot, AStaleLidarLeavesTheScanOutAndNamesTheDevice) {
  Fixture f;
  for (int i = 0; i < 10; ++i) f.cycle({});
  ASSERT_NE(f.frame.scan, nullptr);
  // The LIDAR falls silent: the scan pointer is null (the core ages the last one), and past the
  // timeout the device is stale with a fault naming it; the other devices go on.
  int null_scans = 0;
  for (int i = 0; i < 12; ++i) {
    f.cycle({}, /*scan=*/false);
    if (!f.frame.scan) ++null_scans;
    EXPECT_NE(f.frame.magnetometer, nullptr);
    EXPECT_NE(f.frame.odometry, nullptr);
  }
  EXPECT_EQ(null_scans, 12);
  const DeviceState l = f.state("lidar");
  EXPECT_TRUE(l.stale);
  EXPECT_TRUE(l.connected);
  EXPECT_EQ(l.fault, std::string("lidar ") + kLidar + ": no data for more than 0.20 s");
  EXPECT_EQ(f.state("base").fault, "");
  f.cycle({});
  ASSERT_NE(f.frame.scan, nullptr);
  EXPECT_EQ(f.state("lidar").fault, "");
  EXPECT_EQ(f.devices.opens[kLidar], 1);  // silent 0.3 s < reopen_silence_s: not reopened
}

TEST(RealRobot, StaleTelemetryMakesTheDriverCommandAStop) {
  Fixture f;
  for (int i = 0; i < 5; ++i) f.cycle({0.4, 0.1});
  EXPECT_NE(f.base_input.find("V,"), std::string::npos);
  f.base_input.clear();
  for (int i = 0; i < 6; ++i) f.cycle({0.4, 0.1}, true, true, /*telemetry=*/false);
  // 0.15 s without telemetry > 0.1 s: the lines sent are stops now, whatever was commanded.
  EXPECT_EQ(f.frame.odometry, nullptr);
  EXPECT_TRUE(f.state("base").stale);
  EXPECT_NE(f.state("base").fault.find("base serial:/dev/base"), std::string::npos);
  const std::string sent = f.base_input;
  const auto last_line = sent.substr(sent.rfind('\n', sent.size() - 2) + 1);
  EXPECT_EQ(last_line.rfind("S,", 0), 0u) << sent;
}

TEST(RealRobot, ADisconnectedDeviceIsReopenedWithBackoff) {
  Fixture f;
  for (int i = 0; i < 4; ++i) f.cycle({});
  f.link(kMag)->unplug();
  f.devices.refuse[kMag] = true;
  f.cycle({});
  DeviceState m = f.state("magnetometer");
  EXPECT_FALSE(m.connected);
  EXPECT_NE(m.fault.find("magnetometer serial:/dev/mag"), std::string::npos) << m.fault;
  EXPECT_NE(m.fault.find("reopening with backoff"), std::string::npos) << m.fault;
  // Reopen attempts at +0.5 s, then 1 s and 2 s later (exponential backoff from 0.5 s).
  std::vector<double> attempts;
  int opens = f.devices.opens[kMag];
  const double t0 = f.t;
  for (int i = 0; i < 200; ++i) {
    f.cycle({});
    EXPECT_NE(f.frame.scan, nullptr);  // the LIDAR goes on meanwhile
    if (f.devices.opens[kMag] != opens) {
      attempts.push_back(f.t - 0.025 - t0);
      opens = f.devices.opens[kMag];
    }
  }
  ASSERT_GE(attempts.size(), 3u);
  EXPECT_NEAR(attempts[0], 0.5, 0.03);
  EXPECT_NEAR(attempts[1] - attempts[0], 1.0, 0.03);
  EXPECT_NEAR(attempts[2] - attempts[1], 2.0, 0.03);
  EXPECT_NE(f.state("magnetometer").last_error.find("No such file"), std::string::npos);
  // Plugged in again: the next attempt opens it, samples flow, the fault clears.
  f.devices.refuse[kMag] = false;
  for (int i = 0; i < 200 && !f.state("magnetometer").connected; ++i) f.cycle({});
  f.cycle({});
  m = f.state("magnetometer");
  EXPECT_TRUE(m.connected);
  EXPECT_EQ(m.reconnects, 1u);
  EXPECT_EQ(m.fault, "");
  EXPECT_NE(f.frame.magnetometer, nullptr);
}

TEST(RealRobot, ABaseThatRebootsIsReopenedAndOdometryResumesWithoutAJump) {
  Fixture f;
  for (int i = 0; i < 4; ++i) f.cycle({0.5, 0});
  f.link(kBase)->unplug();
  f.cycle({0.5, 0});
  EXPECT_FALSE(f.state("base").connected);
  EXPECT_EQ(f.frame.odometry, nullptr);
  FakeBaseOptions bo;
  bo.track_mm = 500;
  bo.start_ticks = 12345;  // a rebooted base counts from elsewhere: the first line is a reference
  f.base = std::make_unique<FakeBase>(bo);
  for (int i = 0; i < 40; ++i) {
    f.cycle({0.5, 0});
    if (f.frame.odometry) {
      EXPECT_LT(std::abs(f.frame.odometry->delta_left_m), 0.05);
    }
  }
  EXPECT_TRUE(f.state("base").connected);
  EXPECT_EQ(f.state("base").reconnects, 1u);
  EXPECT_NE(f.frame.odometry, nullptr);
}

// The base's battery (B lines) is the base device's `battery`: none before the first report,
// volts and percent as reported, NaN for what the base stops measuring, none once the link is lost.
TEST(RealRobot, TheBasesBatteryIsPassedOnWhileTheBaseIsConnected) {
  Fixture plain;
  for (int i = 0; i < 40; ++i) plain.cycle({});
  EXPECT_FALSE(plain.state("base").battery.has_value());  // a base without B: no battery, never a guess

  Fixture f;
  FakeBaseOptions bo;
  bo.track_mm = 500;
  bo.battery_period_us = 100000;  // one B line per 5 telemetry lines
  bo.battery_voltage_mv = 24150;
  bo.battery_charge_pct = 87;
  f.base = std::make_unique<FakeBase>(bo);
  f.cycle({});
  EXPECT_TRUE(f.state("base").connected);
  EXPECT_FALSE(f.state("base").battery.has_value());  // 20 ms of base time: no report yet
  for (int i = 0; i < 10; ++i) f.cycle({});
  auto b = f.state("base").battery;
  ASSERT_TRUE(b.has_value());
  EXPECT_DOUBLE_EQ(b->voltage_v, 24.15);
  EXPECT_DOUBLE_EQ(b->charge_percent, 87.0);
  f.base->set_battery(-1, 86);
  for (int i = 0; i < 10; ++i) f.cycle({});
  b = f.state("base").battery;
  ASSERT_TRUE(b.has_value());
  EXPECT_TRUE(std::isnan(b->voltage_v));
  EXPECT_DOUBLE_EQ(b->charge_percent, 86.0);
  EXPECT_FALSE(f.state("lidar").battery.has_value());
  f.link(kBase)->unplug();
  f.cycle({});
  EXPECT_FALSE(f.state("base").connected);
  EXPECT_FALSE(f.state("base").battery.has_value());
}

TEST(RealRobot, GarbageOnEveryLineIsCountedNeverFatal) {
  Fixture f;
  f.cycle({});
  std::uint64_t seed = 7;
  auto noise = [&seed](std::size_t n) {
    std::string s;
    for (std::size_t i = 0; i < n; ++i) {
      seed = seed * 6364136223846793005ull + 1442695040888963407ull;
      s += static_cast<char>(seed >> 56);
    }
    return s;
  };
  int scans = 0, mags = 0, odos = 0;
  for (int i = 0; i < 60; ++i) {
    // Noise, then a terminator so that each parser resynchronises (SCIP: empty line; base: LF).
    f.link(kLidar)->write(noise(50) + "\n\n");
    f.link(kMag)->write(std::string("\x75\x65\x80\x10", 4) + noise(50));  // a false sync
    f.link(kBase)->write(noise(30) + "\n");
    f.cycle({0.2, 0});
    scans += f.frame.scan != nullptr;
    mags += f.frame.magnetometer != nullptr;
    odos += f.frame.odometry != nullptr;
  }
  for (const char* n : {"lidar", "magnetometer", "base"}) {
    const DeviceState d = f.state(n);
    EXPECT_TRUE(d.connected) << n << ": " << d.last_error;
    EXPECT_GT(d.bad_messages, 0u) << n;
  }
  EXPECT_GE(scans, 50);
  EXPECT_GE(mags, 55);
  EXPECT_GE(odos, 55);
}

TEST(RealRobot, AnUnreachableRobotIsAllFaultsAndNoFrames) {
  Fixture f;
  f.devices.refuse[kLidar] = f.devices.refuse[kMag] = f.devices.refuse[kBase] = true;
  for (int i = 0; i < 10; ++i) {
    f.cycle({1.0, 0});
    EXPECT_EQ(f.frame.scan, nullptr);
    EXPECT_EQ(f.frame.magnetometer, nullptr);
    EXPECT_EQ(f.frame.odometry, nullptr);
  }
  for (const char* n : {"lidar", "magnetometer", "base"}) {
    EXPECT_FALSE(f.state(n).connected);
    EXPECT_NE(f.state(n).fault.find("open: No such file"), std::string::npos) << f.state(n).fault;
  }
}

// Paced by the LIDAR (issue 22): the runtime waits in wait_input() for a whole scan and sends the
// command decided from it with send_command() at once.
TEST(RealRobot, WaitInputReturnsOnceTheScanIsWhole) {
  Fixture f;
  for (int i = 0; i < 3; ++i) f.cycle({});
  ASSERT_TRUE(f.robot->input_paced());
  const std::string scan = f.urg->produce();
  f.link(kLidar)->write(scan.substr(0, scan.size() / 2));
  EXPECT_FALSE(f.robot->wait_input(0.0, -1));  // half a scan: not yet (it stays in the parser)
  f.link(kLidar)->write(scan.substr(scan.size() / 2));
  // Whole now: returns at once (a wrong implementation would wait the hour and time out).
  EXPECT_TRUE(f.robot->wait_input(3600.0, -1));
  EXPECT_TRUE(f.robot->wait_input(3600.0, -1));  // still pending until a cycle takes it
  f.cycle({}, /*scan=*/false);
  ASSERT_NE(f.frame.scan, nullptr);
  // The fake's third scan (the first cycle opened the links, the next two each had one).
  EXPECT_NEAR(f.frame.scan->ranges_m[4], FakeUrg::range_mm(1, 2, 4, f.urg->options()) * 1e-3, 1e-6);
  f.cycle({}, /*scan=*/false);
  EXPECT_EQ(f.frame.scan, nullptr);  // taken once
}

TEST(RealRobot, ACommandWakesTheWaitForTheLidar) {
  Fixture f;
  for (int i = 0; i < 3; ++i) f.cycle({});
  const int wake = ::eventfd(1, EFD_NONBLOCK | EFD_CLOEXEC);  // signalled: a command is queued
  ASSERT_GE(wake, 0);
  EXPECT_FALSE(f.robot->wait_input(3600.0, wake));  // at once, without a scan
  ::close(wake);
}

TEST(RealRobot, ASentCommandIsNotSentAgainByTheNextCycle) {
  Fixture f;
  for (int i = 0; i < 5; ++i) f.cycle({0.4, 0.1});
  f.robot->send_command({0.3, 0.0});
  const std::string now = f.link(kBase)->read();
  EXPECT_NE(now.find(",300,0*"), std::string::npos) << now;  // 300 mm/s, 0 mrad/s
  EXPECT_EQ(now.rfind("V,", 0), 0u) << now;
  f.base->on_input(now);
  f.cycle({0.3, 0.0});  // the same command: it went out already
  EXPECT_EQ(f.base_input.find("V,"), std::string::npos) << f.base_input;
  f.cycle({0.3, 0.0});  // not sent by send_command this time: the cycle sends it (the base's watchdog)
  EXPECT_NE(f.base_input.find("V,"), std::string::npos) << f.base_input;
  f.robot->send_command({0.3, 0.0});
  f.base->on_input(f.link(kBase)->read());
  f.cycle({0.0, 0.0});  // another command than the one sent (a shutdown's stop): sent
  EXPECT_NE(f.base_input.find("V,"), std::string::npos) << f.base_input;
}

}  // namespace
}  // namespace magnav::test
