// Closed loop on a tiny kinematic world: the signs of the whole chain (scan -> lateral offset ->
// omega -> motion) are right, and pure heading followers cannot remove a lateral offset, which
// is physically why the odometry and magnetic navigators drift in the paper (Table 2).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "nav/navigation_core.h"
#include "nav/teach_recorder.h"
#include "nav_test_util.h"

namespace magnav::nav {
namespace {

constexpr double kLeftWallY = 2.0, kRightWallY = -3.0;  // world y of two long walls [m]
constexpr double kDeviation = 0.3;                      // magnetic azimuth = heading + this
constexpr double kDt = 0.025;

// Scan of the two walls from the true pose; only the beams near +-90 deg (the lateral windows)
// are simulated, which keeps the test fast.
// The walls run from x = -inf to walls_end_x (beyond it: an open, landmark-less area).
// min_abs_bearing_deg widens the simulated beams towards the front (a moving thing's returns are
// judged against the scan 1 m back, which sees it at 30-50 deg).
void scan_walls(LidarScan& s, const Pose2& p, double walls_end_x = INFINITY,
                double min_abs_bearing_deg = 50.0) {
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    const double b = testing::bearing(s, i);
    if (std::abs(b) < min_abs_bearing_deg * M_PI / 180.0 || std::abs(b) > 100.0 * M_PI / 180.0) continue;
    const double phi = p.theta_rad + b;
    const double sp = std::sin(phi);
    s.valid[i] = 0;
    if (std::abs(sp) < 1e-9) continue;
    const double r = ((sp > 0 ? kLeftWallY : kRightWallY) - p.y_m) / sp;
    if (r > 0.1 && r < 30.0 && p.x_m + r * std::cos(phi) <= walls_end_x) {
      s.ranges_m[i] = static_cast<float>(r);
      s.valid[i] = 1;
    }
  }
}

// Moves p by ds along the arc that turns it by dth (exact unicycle increments) and returns the
// wheel odometry of that motion at time t.
OdometrySample move(Pose2& p, double ds, double dth, double t, double half_base) {
  p.x_m += ds * std::cos(p.theta_rad + 0.5 * dth);
  p.y_m += ds * std::sin(p.theta_rad + 0.5 * dth);
  p.theta_rad += dth;
  return OdometrySample{t, ds - dth * half_base, ds + dth * half_base};
}

double bz_at(double x_m) {  // a few anomalies so that the localizer has landmarks
  double bz = 0.45;
  for (double c : {7.0, 19.0, 33.0, 48.0}) bz += 0.02 * std::exp(-0.5 * std::pow((x_m - c) / 0.6, 2));
  return bz;
}

// Teach a straight route along the x axis at 0.6 m/s.
std::shared_ptr<RouteMap> teach(const NavOptions& o, double length_m = 60.0,
                                double walls_end_x = INFINITY) {
  SensorTeacher teacher(o);
  LidarScan scan = testing::empty_scan(0.0);
  Pose2 p;
  for (int k = 0; k <= length_m / (0.6 * kDt); ++k) {
    const double t = k * kDt;
    const double ds = k == 0 ? 0.0 : 0.6 * kDt;
    p.x_m += ds;
    OdometrySample odo{t, ds, ds};
    MagnetometerSample mag{t, bz_at(p.x_m), p.theta_rad + kDeviation};
    scan.stamp_s = t;
    scan_walls(scan, p, walls_end_x);
    SensorFrame f{t, &odo, &mag, &scan};
    EXPECT_FALSE(teacher.step(f));
  }
  return std::make_shared<RouteMap>(teacher.finish());
}

struct Result {
  double final_lateral_m;
  double max_abs_omega;
  int recovered_cycles = 0;  // MNPC driving only through recovery (telemetry says so)
  double first_recovery_travel_m = NAN;  // odometric travel of the first such cycle
};

Result repeat(Method method, double y0_m) {
  NavOptions o;
  static const auto route = teach(o);
  NavigationCore core(o);
  EXPECT_FALSE(core.set_route(route));
  core.set_method(method);
  core.start(0.0);
  Pose2 truth{0.0, y0_m, 0.0};
  LidarScan scan = testing::empty_scan(0.0);
  Command cmd;
  Result r{0.0, 0.0};
  const double half_base = 0.5 * o.wheel_base_meters;
  for (int k = 1; k < 40.0 / (0.6 * kDt); ++k) {  // 40 m
    const double t = k * kDt;
    // Apply the last command for one period.
    OdometrySample odo = move(truth, cmd.v_mps * kDt, cmd.omega_radps * kDt, t, half_base);
    MagnetometerSample mag{t, bz_at(truth.x_m), truth.theta_rad + kDeviation};
    scan.stamp_s = t;
    scan_walls(scan, truth);
    SensorFrame f{t, &odo, &mag, &scan};
    const Telemetry& tel = core.step(f);
    EXPECT_TRUE(std::isfinite(tel.command.omega_radps));
    cmd = tel.command;
    r.max_abs_omega = std::max(r.max_abs_omega, std::abs(cmd.omega_radps));
    if (tel.recovery.state == RecoveryState::kActive && tel.winner == 3 &&
        tel.navigators[3].recovered && std::isfinite(tel.recovery.offset_m)) {
      if (r.recovered_cycles++ == 0) r.first_recovery_travel_m = tel.odometry_d_m;
    }
  }
  r.final_lateral_m = truth.y_m;
  return r;
}

TEST(ClosedLoop, LateralCompensationConvergesHeadingFollowersKeepTheOffset) {
  for (Method m : {Method::kDcs, Method::kMnpc, Method::kGeometric, Method::kDcsHysteresis}) {
    for (double y0 : {0.5, -0.5}) {
      const Result r = repeat(m, y0);
      std::cout << to_string(m) << ": start " << y0 << " m off, after 40 m " << r.final_lateral_m
                << " m, max |omega| " << r.max_abs_omega << " rad/s\n";
      EXPECT_LT(std::abs(r.final_lateral_m), 0.03) << to_string(m) << " y0 " << y0;
    }
  }
  for (Method m : {Method::kOdometry, Method::kMagnetic}) {
    const Result r = repeat(m, 0.5);
    std::cout << to_string(m) << ": start 0.5 m off, after 40 m " << r.final_lateral_m << " m\n";
    EXPECT_NEAR(r.final_lateral_m, 0.5, 0.05) << to_string(m);  // heading only: the offset stays
  }
}

// Issue 19's "no way back once off": started 1.5 m off (beyond the paper's 1.0 m LIDAR threshold)
// the paper's dcs never trusts the LIDAR again and the magnetic navigator keeps the offset; the
// extension dcs_recovery re-acquires it from both walls once drift can explain it (0.3 m + 0.05 m
// per metre since the start: after 24 m) and brings the robot back.
TEST(ClosedLoop, RecoveryBringsARobotOneAndAHalfMetresOffBack) {
  for (double y0 : {1.5, -1.5}) {
    const Result paper = repeat(Method::kDcs, y0);
    const Result rec = repeat(Method::kDcsRecovery, y0);
    std::cout << "start " << y0 << " m off, after 40 m: dcs " << paper.final_lateral_m
              << " m, dcs_recovery " << rec.final_lateral_m << " m\n";
    EXPECT_NEAR(paper.final_lateral_m, y0, 0.1);
    EXPECT_EQ(paper.recovered_cycles, 0);
    EXPECT_LT(std::abs(rec.final_lateral_m), 0.05);
    EXPECT_GT(rec.recovered_cycles, 0);
    EXPECT_NEAR(rec.first_recovery_travel_m, 24.0, 1.0);
  }
}

// A person (radius 0.2 m) walking alongside at world y = 1.4 m, 0.3 m ahead of the robot, from
// x = 10 m to 30 m: their near side is 0.8 m nearer than the left wall the map holds (2.0 m), within
// the paper's 1.0 m threshold, so the paper's rule accepts it and MNPC steers away from it (to
// -0.4 m: the mean of the two sides' offsets). dcs_recovery leaves the walker's returns out of the
// windows (they moved into space the scan 1 m back saw free) and keeps the path.
double walker_max_lateral(Method method, int* moved_in_scans) {
  NavOptions o;
  static const auto route = teach(o);
  NavigationCore core(o);
  EXPECT_FALSE(core.set_route(route));
  core.set_method(method);
  core.start(0.0);
  Pose2 truth;
  LidarScan scan = testing::empty_scan(0.0);
  Command cmd;
  const double half_base = 0.5 * o.wheel_base_meters;
  double worst = 0.0;
  *moved_in_scans = 0;
  for (int k = 1; k < 40.0 / (0.6 * kDt); ++k) {
    const double t = k * kDt;
    OdometrySample odo = move(truth, cmd.v_mps * kDt, cmd.omega_radps * kDt, t, half_base);
    MagnetometerSample mag{t, bz_at(truth.x_m), truth.theta_rad + kDeviation};
    scan.stamp_s = t;
    scan_walls(scan, truth, INFINITY, 20.0);
    if (truth.x_m > 10.0 && truth.x_m < 30.0) {
      const double cx = truth.x_m + 0.3, cy = 1.4, rad = 0.2;
      for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
        const double bb = std::abs(testing::bearing(scan, i));
        if (bb < 20.0 * M_PI / 180.0 || bb > 100.0 * M_PI / 180.0) continue;  // scan_walls' beams
        const double phi = truth.theta_rad + testing::bearing(scan, i);
        const double dx = std::cos(phi), dy = std::sin(phi);
        const double fx = truth.x_m - cx, fy = truth.y_m - cy;
        const double b = fx * dx + fy * dy, disc = b * b - (fx * fx + fy * fy - rad * rad);
        if (disc < 0.0) continue;
        const double hit = -b - std::sqrt(disc);
        if (hit > 0.1 && (!scan.valid[i] || hit < scan.ranges_m[i])) {
          scan.ranges_m[i] = static_cast<float>(hit);
          scan.valid[i] = 1;
        }
      }
    }
    SensorFrame f{t, &odo, &mag, &scan};
    const Telemetry& tel = core.step(f);
    cmd = tel.command;
    if (tel.dynamic_returns.moved_in > 0) ++*moved_in_scans;
    worst = std::max(worst, std::abs(truth.y_m));
  }
  return worst;
}

TEST(ClosedLoop, APersonWalkingAlongsideTurnsDcsAsideNotDcsRecovery) {
  int paper_moved = 0, rec_moved = 0;
  const double paper = walker_max_lateral(Method::kDcs, &paper_moved);
  const double rec = walker_max_lateral(Method::kDcsRecovery, &rec_moved);
  std::cout << "walker alongside 10-30 m: max |lateral| dcs " << paper << " m, dcs_recovery " << rec
            << " m (" << rec_moved << " scans with moved-in returns)\n";
  EXPECT_GT(paper, 0.25);
  EXPECT_EQ(paper_moved, 0);  // the paper's method does not filter
  EXPECT_LT(rec, 0.05);
  EXPECT_GT(rec_moved, 1000);  // most of the walker's 33 s (1 330 scans)
}

// A 90 deg corner of radius 1.0 m, perfect odometry, the odometry navigator: the lateral error
// through the corner comes from the control law alone. Without the curvature feed-forward the
// heading loop lags and the robot swings out; with it, it follows.
double corner_max_error(double feedforward_gain) {
  NavOptions o;
  o.control.curvature_feedforward_gain = feedforward_gain;
  const double v = o.control.speed_mps, radius = 1.0;
  const double half_base = 0.5 * o.wheel_base_meters;
  // Teach: 10 m straight, the arc, 10 m straight, as exact wheel increments.
  SensorTeacher teacher(o);
  std::vector<Pose2> taught;
  Pose2 p;
  const double arc_start = 10.0, arc_end = 10.0 + 0.5 * M_PI * radius, end = arc_end + 10.0;
  double travel = 0.0;
  for (int k = 0; travel < end; ++k) {
    const double t = k * kDt;
    const double ds = k == 0 ? 0.0 : v * kDt;
    const double dth = (travel >= arc_start && travel < arc_end) ? ds / radius : 0.0;
    OdometrySample odo = move(p, ds, dth, t, half_base);
    travel += ds;
    taught.push_back(p);
    MagnetometerSample mag{t, 0.45, p.theta_rad + kDeviation};
    SensorFrame f{t, &odo, &mag, nullptr};
    EXPECT_FALSE(teacher.step(f));
  }
  auto route = std::make_shared<RouteMap>(teacher.finish());
  NavigationCore core(o);
  EXPECT_FALSE(core.set_route(route));
  core.set_method(Method::kOdometry);
  core.start(0.0);
  Pose2 truth;
  Command cmd;
  double worst = 0.0;
  for (int k = 1; k < 25.0 / (v * kDt); ++k) {
    const double t = k * kDt;
    OdometrySample odo = move(truth, cmd.v_mps * kDt, cmd.omega_radps * kDt, t, half_base);
    MagnetometerSample mag{t, 0.45, truth.theta_rad + kDeviation};
    SensorFrame f{t, &odo, &mag, nullptr};
    const Telemetry& tel = core.step(f);
    cmd = tel.command;
    if (tel.done) break;
    double nearest = 1e9;  // distance to the taught trajectory (dense: 1.5 cm apart)
    for (const Pose2& q : taught) nearest = std::min(nearest, std::hypot(q.x_m - truth.x_m, q.y_m - truth.y_m));
    worst = std::max(worst, nearest);
  }
  return worst;
}

TEST(ClosedLoop, CurvatureFeedForwardFollowsCorners) {
  const double without = corner_max_error(0.0);
  const double with = corner_max_error(1.0);
  std::cout << "90 deg corner, radius 1 m, 0.6 m/s: max error " << without
            << " m without curvature feed-forward, " << with << " m with\n";
  ::testing::Test::RecordProperty("corner_max_error_without_ff_m", std::to_string(without));
  ::testing::Test::RecordProperty("corner_max_error_with_ff_m", std::to_string(with));
  EXPECT_LT(with, 0.5 * without);
  EXPECT_LT(with, 0.1);
}

// A compass that repeats 1.5 deg off the teach day's reading (a bias between the days), walls on
// both sides for 30 m, then 30 m of open ground where the windows see nothing. Returns the true
// lateral position (y) where the walls end and 30 m later, for MNPC.
struct BiasRun {
  double at_walls_end_m, after_open_m;
};
BiasRun compass_bias_run(double integral_gain) {
  constexpr double kWallsEnd = 30.0, kBias = 1.5 * M_PI / 180.0;
  NavOptions o;
  o.control.lateral_integral_gain_rad_per_square_meter = integral_gain;
  const auto route = teach(o, 70.0, kWallsEnd);
  LidarScan scan = testing::empty_scan(0.0);
  NavigationCore core(o);
  EXPECT_FALSE(core.set_route(route));
  core.set_method(Method::kMnpc);
  core.start(0.0);
  Pose2 truth;
  Command cmd;
  BiasRun r{NAN, NAN};
  const double half_base = 0.5 * o.wheel_base_meters;
  for (int k = 1; truth.x_m < kWallsEnd + 30.0; ++k) {
    const double t = k * kDt;
    OdometrySample odo = move(truth, cmd.v_mps * kDt, cmd.omega_radps * kDt, t, half_base);
    if (!std::isfinite(r.at_walls_end_m) && truth.x_m >= kWallsEnd) r.at_walls_end_m = truth.y_m;
    MagnetometerSample mag{t, bz_at(truth.x_m), truth.theta_rad + kDeviation + kBias};
    scan.stamp_s = t;
    scan_walls(scan, truth, kWallsEnd);
    const Telemetry& tel = core.step(SensorFrame{t, &odo, &mag, &scan});
    cmd = tel.command;
    if (tel.done || k > 100000) break;
  }
  r.after_open_m = truth.y_m;
  return r;
}

// Integral action (ControlOptions::lateral_integral_gain_rad_per_square_meter): between the walls
// the proportional law alone holds the robot at a steady offset (bias / lateral gain) with its
// true heading along the path; where the walls end it follows the biased compass and drifts about
// bias x distance. The integral term learns the bias between the walls and keeps compensating it
// in the open.
TEST(ClosedLoop, IntegralActionCarriesACompassBiasAcrossALandmarkLessArea) {
  const BiasRun p_only = compass_bias_run(0.0);
  const BiasRun pi = compass_bias_run(NavOptions{}.control.lateral_integral_gain_rad_per_square_meter);
  const double drift_p = std::abs(p_only.after_open_m - p_only.at_walls_end_m);
  const double drift_pi = std::abs(pi.after_open_m - pi.at_walls_end_m);
  std::cout << "compass 1.5 deg off, 30 m of walls then 30 m open, MNPC: P only " << p_only.at_walls_end_m
            << " m at the walls' end, drift " << drift_p << " m in the open; PI " << pi.at_walls_end_m
            << " m, drift " << drift_pi << " m\n";
  EXPECT_GT(drift_p, 0.5);                      // 1.5 deg x 30 m = 0.79 m: the physics
  EXPECT_LT(drift_pi, 0.25 * drift_p);          // the integral carries the bias
  EXPECT_LT(std::abs(pi.at_walls_end_m), 0.05); // and removes the steady offset between the walls
  EXPECT_GT(std::abs(p_only.at_walls_end_m), 0.02);
}

}  // namespace
}  // namespace magnav::nav
