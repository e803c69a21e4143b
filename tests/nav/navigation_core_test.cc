// NavigationCore::step: stops with reasons, obstacle stop and resume, methods, telemetry.
#include "nav/navigation_core.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <utility>

#include "nav_test_util.h"

namespace magnav::nav {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Drives a NavigationCore on a straight 50 m route with walls at 2 m (left) and 3 m (right),
// field 0.45 G, azimuth 0.3 rad, at 40 Hz.
class CoreFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    core_ = std::make_unique<NavigationCore>(options_);
    route_ = testing::straight_route(50.0);
    ASSERT_FALSE(core_->set_route(route_));
    core_->start(0.0);
    scan_ = testing::empty_scan(0.0);
    testing::add_wall(scan_, 2.0);
    testing::add_wall(scan_, -3.0);
  }

  // One cycle at t with the robot moving `ds` metres straight.
  const Telemetry& cycle(double ds = 0.015, bool odo = true, bool mag = true, bool lidar = true) {
    t_ += 0.025;
    odo_ = OdometrySample{t_, ds, ds};
    mag_ = MagnetometerSample{t_, bz_, theta_y_};
    scan_.stamp_s = t_;
    SensorFrame f{t_, odo ? &odo_ : nullptr, mag ? &mag_ : nullptr, lidar ? &scan_ : nullptr};
    return core_->step(f);
  }

  NavOptions options_;
  std::unique_ptr<NavigationCore> core_;
  std::shared_ptr<RouteMap> route_;
  LidarScan scan_;
  OdometrySample odo_;
  MagnetometerSample mag_;
  double t_ = 0.0;
  double bz_ = 0.45, theta_y_ = 0.3;
};

TEST_F(CoreFixture, DrivesWithMnpcWhenEverythingAgrees) {
  const Telemetry* t = nullptr;
  for (int i = 0; i < 40; ++i) t = &cycle();
  EXPECT_EQ(t->stop, StopReason::kNone) << to_string(t->stop) << " " << t->detail.data();
  EXPECT_EQ(t->winner, static_cast<std::uint8_t>(NavigatorId::kMnpc));
  EXPECT_DOUBLE_EQ(t->command.v_mps, options_.control.speed_mps);
  EXPECT_NEAR(t->command.omega_radps, 0.0, 1e-9);
  EXPECT_NEAR(t->d_m, 40 * 0.015, 0.05);
  EXPECT_NEAR(t->evidence.left.g_t_m, 2.0, 1e-5);
  EXPECT_NEAR(t->evidence.right.g_t_m, 3.0, 1e-5);
  EXPECT_NEAR(t->pm, 1.0, 1e-12);
  for (const auto& n : t->navigators) EXPECT_TRUE(n.eligible);
}

TEST_F(CoreFixture, NoRouteAndInvalidRouteStop) {
  NavigationCore core(options_);
  SensorFrame f{1.0, nullptr, nullptr, nullptr};
  EXPECT_EQ(core.step(f).stop, StopReason::kNoRoute);
  auto bad = std::make_shared<RouteMap>(std::vector<RouteNode>{RouteNode{}});
  EXPECT_TRUE(core.set_route(bad));
  const Telemetry& t = core.step(f);
  EXPECT_EQ(t.stop, StopReason::kInvalidRoute);
  EXPECT_NE(std::string(t.detail.data()).find("2 nodes"), std::string::npos) << t.detail.data();
  EXPECT_EQ(t.command.v_mps, 0.0);
}

TEST_F(CoreFixture, InvalidInputStopsWithAReasonAndNeverNaN) {
  for (int i = 0; i < 10; ++i) cycle();
  auto check = [&](const Telemetry& t, StopReason expected, const char* name) {
    EXPECT_EQ(t.stop, expected) << name << ": " << to_string(t.stop);
    EXPECT_EQ(t.command.v_mps, 0.0) << name;
    EXPECT_EQ(t.command.omega_radps, 0.0) << name;
    EXPECT_TRUE(std::isfinite(t.command.v_mps) && std::isfinite(t.command.omega_radps));
    EXPECT_NE(t.detail[0], '\0') << name << ": a stop names its reason";
  };
  // NaN / inf in each sensor.
  for (double bad : {kNaN, kInf, -kInf}) {
    t_ += 0.025;
    odo_ = OdometrySample{t_, bad, 0.015};
    mag_ = MagnetometerSample{t_, bz_, theta_y_};
    SensorFrame f{t_, &odo_, &mag_, &scan_};
    check(core_->step(f), StopReason::kInvalidInput, "odometry");
    t_ += 0.025;
    odo_ = OdometrySample{t_, 0.015, 0.015};
    mag_ = MagnetometerSample{t_, bad, theta_y_};
    f = SensorFrame{t_, &odo_, &mag_, &scan_};
    check(core_->step(f), StopReason::kInvalidInput, "magnetometer bz");
    t_ += 0.025;
    odo_ = OdometrySample{t_, 0.015, 0.015};
    mag_ = MagnetometerSample{t_, bz_, bad};
    f = SensorFrame{t_, &odo_, &mag_, &scan_};
    check(core_->step(f), StopReason::kInvalidInput, "magnetometer theta_y");
    LidarScan s = scan_;
    s.stamp_s = t_ += 0.025;
    s.ranges_m[900] = static_cast<float>(bad);
    s.valid[900] = 1;
    odo_ = OdometrySample{t_, 0.015, 0.015};
    f = SensorFrame{t_, &odo_, nullptr, &s};
    check(core_->step(f), StopReason::kInvalidInput, "scan range");
    t_ += 0.025;
    f = SensorFrame{bad, &odo_, nullptr, nullptr};
    check(core_->step(f), StopReason::kInvalidInput, "frame stamp");
  }
  // Empty scan, wrong beam count, mismatched valid[].
  {
    LidarScan s = scan_;
    s.stamp_s = t_ += 0.025;
    s.ranges_m.clear();
    s.valid.clear();
    odo_ = OdometrySample{t_, 0.015, 0.015};
    SensorFrame f{t_, &odo_, nullptr, &s};
    check(core_->step(f), StopReason::kInvalidInput, "empty scan");
    s = testing::empty_scan(t_ += 0.025, 1080);
    odo_ = OdometrySample{t_, 0.015, 0.015};
    f = SensorFrame{t_, &odo_, nullptr, &s};
    check(core_->step(f), StopReason::kInvalidInput, "wrong beam count");
    s = scan_;
    s.stamp_s = t_ += 0.025;
    s.valid.pop_back();
    odo_ = OdometrySample{t_, 0.015, 0.015};
    f = SensorFrame{t_, &odo_, nullptr, &s};
    check(core_->step(f), StopReason::kInvalidInput, "valid size");
  }
  // Time going backwards: the frame, and one sensor's stamp.
  {
    SensorFrame f{t_ - 1.0, nullptr, nullptr, nullptr};
    check(core_->step(f), StopReason::kTimeBackwards, "frame time");
    t_ += 0.025;
    odo_ = OdometrySample{t_ - 5.0, 0.015, 0.015};
    f = SensorFrame{t_, &odo_, nullptr, nullptr};
    check(core_->step(f), StopReason::kTimeBackwards, "odometry time");
  }
  // And it recovers once the input is good again.
  const Telemetry& t = cycle();
  EXPECT_EQ(t.stop, StopReason::kNone) << to_string(t.stop) << " " << t.detail.data();
}

TEST_F(CoreFixture, StaleOdometryStops) {
  for (int i = 0; i < 10; ++i) cycle();
  const Telemetry* t = nullptr;
  for (int i = 0; i < 5; ++i) t = &cycle(0.0, /*odo=*/false);
  // 5 cycles * 25 ms = 125 ms > 100 ms timeout.
  EXPECT_EQ(t->stop, StopReason::kOdometryStale);
  EXPECT_GT(t->evidence.odometry_age_s, options_.arbiter.odometry_timeout_seconds);
  EXPECT_FALSE(t->navigators[0].eligible);
  EXPECT_EQ(t->navigators[0].why_not, IneligibleReason::kOdometryStale);
  EXPECT_EQ(t->command.v_mps, 0.0);
}

TEST_F(CoreFixture, ObstacleStopsAndResumesAfterClearTime) {
  for (int i = 0; i < 10; ++i) cycle();
  LidarScan clear = scan_;
  testing::add_point(scan_, 0.6, 0.05);
  testing::add_point(scan_, 0.6, -0.05);
  const Telemetry& t = cycle();
  EXPECT_EQ(t.stop, StopReason::kObstacle);
  EXPECT_TRUE(t.obstacle);
  EXPECT_NEAR(t.obstacle_distance_m, 0.6, 0.01);
  EXPECT_EQ(t.command.v_mps, 0.0);
  EXPECT_EQ(t.command.omega_radps, 0.0);
  scan_ = clear;
  // Clear for less than clear_time (0.5 s): still stopped; then it drives again.
  int stopped_cycles = 0;
  for (int i = 0; i < 40 && cycle(0.0).stop == StopReason::kObstacle; ++i) ++stopped_cycles;
  EXPECT_EQ(stopped_cycles, 20);  // first clear scan starts the clock; 20 * 25 ms = 0.5 s
  EXPECT_GT(cycle().command.v_mps, 0.0);
}

TEST_F(CoreFixture, RouteEndStops) {
  const Telemetry* t = nullptr;
  for (int i = 0; i < 2000 && (t == nullptr || !t->done); ++i) t = &cycle(0.05);
  ASSERT_TRUE(t->done);
  EXPECT_EQ(t->stop, StopReason::kRouteEnd);
  EXPECT_GE(t->d_m, 50.0 - options_.route_end_tolerance_meters - 0.05);
}


// A flickering LIDAR (a pedestrian in the left window every other 0.15 s): the paper's rule
// switches at every flicker; dcs_hysteresis drops out at once but takes MNPC back only after
// 0.5 s of continuous eligibility, and never lets an ineligible navigator drive.
TEST_F(CoreFixture, HysteresisSuppressesChattering) {
  LidarScan clean = scan_;
  LidarScan pedestrian = scan_;
  testing::add_point(pedestrian, 0.4, 0.8);  // bearing 63 deg, |y| = 0.8 vs 2.0: off 1.2 m
  int switches[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    core_->set_method(k == 0 ? Method::kDcs : Method::kDcsHysteresis);
    core_->start(t_);
    std::uint8_t last = kNoWinner;
    for (int i = 0; i < 400; ++i) {  // 10 s
      scan_ = (i / 6) % 2 == 0 ? clean : pedestrian;
      const Telemetry& t = cycle();
      ASSERT_EQ(t.stop, StopReason::kNone) << to_string(t.stop);
      ASSERT_NE(t.winner, kNoWinner);
      ASSERT_TRUE(t.navigators[t.winner].eligible) << "cycle " << i;
      if (i > 0 && t.winner != last) ++switches[k];
      last = t.winner;
    }
  }
  std::cout << "winner switches in 10 s of flicker: dcs " << switches[0] << ", dcs_hysteresis "
            << switches[1] << "\n";
  EXPECT_GE(switches[0], 60);
  EXPECT_LE(switches[1], 2);  // down once; the flicker never leaves MNPC eligible for 0.5 s
}

}  // namespace
}  // namespace magnav::nav

namespace magnav::nav {
namespace {

// Integral action in the core: integrated over odometric travel while the navigator's readings
// are reliable, held while they are not (or carry no offset), bounded, and cleared by start().
TEST_F(CoreFixture, LateralIntegralIsIntegratedHeldBoundedAndReset) {
  const auto mnpc = static_cast<std::size_t>(NavigatorId::kMnpc);
  const auto geometric = static_cast<std::size_t>(NavigatorId::kGeometric);
  auto walls = [&](double left_y, double right_y) {
    scan_ = testing::empty_scan(t_);
    if (std::isfinite(left_y)) testing::add_wall(scan_, left_y);
    if (std::isfinite(right_y)) testing::add_wall(scan_, right_y);
  };
  const double ki = options_.control.lateral_integral_gain_rad_per_square_meter;
  walls(1.7, -3.3);  // 0.3 m left of the taught path
  const Telemetry* t = nullptr;
  for (int i = 0; i < 200; ++i) t = &cycle();  // 199 x 0.015 m of travel after the first
  const double expected = -ki * 0.3 * 199 * 0.015;
  EXPECT_NEAR(t->navigators[mnpc].integral_correction_rad, expected, 0.1 * std::abs(expected));
  EXPECT_DOUBLE_EQ(t->navigators[geometric].integral_correction_rad,
                   t->navigators[mnpc].integral_correction_rad);
  EXPECT_EQ(t->navigators[static_cast<std::size_t>(NavigatorId::kMagnetic)].integral_correction_rad, 0.0);

  // Telemetry shows the term the navigator used this cycle (the integral before this cycle's
  // increment), so the held value is the one seen on the first cycle after the change.
  walls(0.5, -3.3);  // |dgl| 1.5 m > 1.0 m: LIDAR unreliable, MNPC and geometric ineligible
  const double learned = cycle().navigators[mnpc].integral_correction_rad;
  for (int i = 0; i < 100; ++i) t = &cycle();
  EXPECT_FALSE(t->navigators[mnpc].eligible);
  EXPECT_DOUBLE_EQ(t->navigators[mnpc].integral_correction_rad, learned);  // held
  EXPECT_DOUBLE_EQ(t->navigators[geometric].integral_correction_rad, learned);

  walls(1.2, -3.8);  // 0.8 m left for a long way: the term stops at its bound
  for (int i = 0; i < 3000; ++i) t = &cycle(0.02);
  EXPECT_NEAR(t->navigators[mnpc].integral_correction_rad,
              -options_.control.max_lateral_integral_correction_rad, 1e-12);

  core_->start(t_);
  walls(2.0, -3.0);
  t = &cycle();
  EXPECT_EQ(t->navigators[mnpc].integral_correction_rad, 0.0);
}

// The robot on the taught path but turned 0.2 rad to the left of it (encoders and compass agree).
// In the route frame the core turns the scan back by theta_t - theta_n before laying the windows:
// no lateral offset, and the turn is in the telemetry. In the robot frame the slanted walls read
// as a 0.12 m offset to the left.
TEST_F(CoreFixture, RouteFrameLateralOffsetIgnoresTheRobotsTurn) {
  constexpr double kTurn = 0.2;
  const auto geometric = static_cast<std::size_t>(NavigatorId::kGeometric);
  // converging: instead of the walls, one on the left converging on the path at 20 deg, placed
  // so that the taught LIDAR position (lidar_ahead_m ahead of the centre, no turn) reads the
  // route's gl_n = 2 at the window's front edge (a clipped minimum: gain 0.826).
  auto turned_offset = [&](LateralFrame frame, double lidar_ahead_m = 0.0,
                           bool converging = false) {
    options_.lateral.frame = frame;
    options_.lidar_forward_offset_meters = lidar_ahead_m;
    theta_y_ = 0.3;
    SetUp();
    cycle();
    // Turn on the spot: the right wheel forward, the left back, by kTurn * wheel base / 2 each.
    t_ += 0.025;
    const double arc = 0.5 * kTurn * options_.wheel_base_meters;
    odo_ = OdometrySample{t_, -arc, arc};
    theta_y_ = 0.3 + kTurn;
    mag_ = MagnetometerSample{t_, bz_, theta_y_};
    scan_ = testing::empty_scan(t_);
    // The walls as the LIDAR sees them: it sits lidar_ahead_m sin(kTurn) left of the path.
    const double sensor_y = lidar_ahead_m * std::sin(kTurn);
    if (converging) {
      const double t20 = std::tan(20.0 * kDegToRad), t60 = std::tan(60.0 * kDegToRad);
      const double y0 = 2.0 * (t60 + t20) / t60;
      // Path-frame points into the turned sensor's frame.
      const double sx = lidar_ahead_m * std::cos(kTurn), c = std::cos(kTurn), sn = std::sin(kTurn);
      auto q = [&](double x, double y) {
        return std::pair<double, double>{c * (x - sx) + sn * (y - sensor_y),
                                         -sn * (x - sx) + c * (y - sensor_y)};
      };
      const auto [ax, ay] = q(lidar_ahead_m, y0);
      const auto [bx, by] = q(lidar_ahead_m + 8.0, y0 - 8.0 * t20);
      testing::add_segment(scan_, ax, ay, bx, by);
    } else {
      testing::add_wall(scan_, 2.0 - sensor_y, 30.0, kTurn);
      testing::add_wall(scan_, -3.0 - sensor_y, 30.0, kTurn);
    }
    SensorFrame f{t_, &odo_, &mag_, &scan_};
    const Telemetry& t = core_->step(f);
    EXPECT_NEAR(t.theta_rad, kTurn, 1e-9);
    EXPECT_NEAR(t.evidence.left.rotation_rad, frame != LateralFrame::kRobot ? kTurn : 0.0, 1e-9);
    EXPECT_NEAR(t.evidence.right.rotation_rad, frame != LateralFrame::kRobot ? kTurn : 0.0, 1e-9);
    return t.navigators[geometric].lateral_offset_m;
  };
  EXPECT_NEAR(turned_offset(LateralFrame::kRoute), 0.0, 1e-4);
  EXPECT_NEAR(turned_offset(LateralFrame::kNode), 0.0, 1e-4);
  EXPECT_GT(turned_offset(LateralFrame::kRobot), 0.1);
  // A LIDAR 0.3 m ahead of the axle is 0.06 m left of the path when turned: the core measures the
  // centre's offset, not the sensor's.
  EXPECT_NEAR(turned_offset(LateralFrame::kRoute, 0.3), 0.0, 1e-4);
  // With the minimum clipped by the front edge, the sensor's 0.06 m moves g by the gain times it
  // (correcting by the full 0.06 m would read 0.013 m more); what is left is the sensor's 6 mm
  // along the path (about 2 mm here). Both read the turned beams' 0.25-deg steps at the edge
  // (3.5 mm).
  const double centred = turned_offset(LateralFrame::kRoute, 0.0, true);
  EXPECT_NEAR(centred, 0.0, 5e-3);
  EXPECT_NEAR(turned_offset(LateralFrame::kRoute, 0.3, true), centred, 3e-3);
}

// The node frame (the default) lays the windows d_t - d_n back along the path, at the node whose
// g_n they are compared with; telemetry says by how much, per side. Between nodes (0.1 m apart)
// the shift runs from +0.05 to -0.05 m; parallel walls read the same from anywhere along them.
TEST_F(CoreFixture, NodeFrameLaysTheWindowsAtTheNode) {
  ASSERT_EQ(options_.lateral.frame, LateralFrame::kNode);
  bool ahead = false, behind = false;
  for (int i = 0; i < 20; ++i) {
    const Telemetry& t = cycle();
    const double node_d = 0.1 * std::round(t.d_m / 0.1);
    EXPECT_NEAR(t.evidence.left.shift_m, t.d_m - node_d, 1e-9) << "cycle " << i;
    EXPECT_NEAR(t.evidence.right.shift_m, t.d_m - node_d, 1e-9);
    EXPECT_NEAR(t.evidence.left.g_t_m, 2.0, 1e-5);
    EXPECT_NEAR(t.evidence.right.g_t_m, 3.0, 1e-5);
    ahead = ahead || t.evidence.left.shift_m > 0.01;
    behind = behind || t.evidence.left.shift_m < -0.01;
  }
  EXPECT_TRUE(ahead && behind);
  options_.lateral.frame = LateralFrame::kRoute;
  SetUp();
  const Telemetry& t = cycle();
  EXPECT_EQ(t.evidence.left.shift_m, 0.0);
  EXPECT_EQ(t.evidence.right.shift_m, 0.0);
}

}  // namespace
}  // namespace magnav::nav
