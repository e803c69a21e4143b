// Kinematics, encoder drift statistics, determinism, teach run and ground truth.
#include <cstring>

#include <gtest/gtest.h>

#include "nav/options.h"
#include "tests/sim/test_util.h"

namespace magnav::sim {
namespace {

using testing::parse;
using testing::tiny_scenario;

std::string robot_json(double left, double right, double noise) {
  return R"("robot": {"left_scale_error": )" + std::to_string(left) +
         R"(, "right_scale_error": )" + std::to_string(right) +
         R"(, "wheel_noise_m_per_sqrt_m": )" + std::to_string(noise) +
         // The encoder and wheel models alone: no traction slip (realism_test.cc checks it).
         R"(, "slip_stiffness": 0})";
}

struct DriveResult {
  double odo_travel = 0, odo_heading = 0, true_travel = 0, true_heading = 0;
};

DriveResult drive_straight(const std::shared_ptr<const Scenario>& sc, std::uint64_t seed,
                           double seconds) {
  SimOptions o;
  o.seed = seed;
  Simulator sim(sc, o);
  nav::SensorFrame f;
  DriveResult r;
  const auto start = sim.truth()->pose;
  const int cycles = static_cast<int>(seconds / sim.period_s());
  for (int i = 0; i < cycles; ++i) {
    sim.cycle({0.6, 0.0}, &f);
    const double l = f.odometry->delta_left_m, rr = f.odometry->delta_right_m;
    r.odo_travel += 0.5 * (l + rr);
    r.odo_heading += (rr - l) / 0.5;
  }
  const auto end = sim.truth()->pose;
  r.true_travel = std::hypot(end.x_m - start.x_m, end.y_m - start.y_m);
  r.true_heading = end.theta_rad - start.theta_rad;
  return r;
}

TEST(Encoders, ScaleErrorMakesOdometryDrift) {
  // Left wheel 0.4% larger than nominal, right 0.1% smaller: the robot turns right while the
  // odometry (nominal calibration) believes it drives straight.
  auto sc = parse(tiny_scenario("", "", robot_json(0.004, -0.001, 0.0)));
  const DriveResult r = drive_straight(sc, 1, 30.0);
  EXPECT_NEAR(r.odo_heading, 0.0, 1e-3);
  const double true_turn = r.odo_travel * (-0.001 - 0.004) / 0.5;  // (dr - dl) / B
  EXPECT_NEAR(r.true_heading, true_turn, 0.1 * std::abs(true_turn));
  // Travel: the odometry under-reads by the mean scale error (arc length ~ chord here).
  const double half = 0.5 * std::abs(r.true_heading);
  const double true_arc = half > 1e-9 ? r.true_travel * half / std::sin(half) : r.true_travel;
  EXPECT_NEAR(r.odo_travel / true_arc, 1.0 / 1.0015, 2e-4);
}

TEST(Encoders, WheelNoiseGivesRandomWalkHeadingWithExpectedSpread) {
  // Zero scale error, noise sigma_w per sqrt(m) on each wheel: heading error after travel s has
  // std sqrt(2 s) sigma_w / B.
  const double sigma_w = 0.003;
  auto sc = parse(tiny_scenario("", "", robot_json(0.0, 0.0, sigma_w)));
  double sum = 0, sum2 = 0;
  const int runs = 40;
  double travel = 0;
  for (int k = 0; k < runs; ++k) {
    const DriveResult r = drive_straight(sc, 100 + static_cast<std::uint64_t>(k), 20.0);
    sum += r.true_heading;
    sum2 += r.true_heading * r.true_heading;
    travel = r.odo_travel;
  }
  const double mean = sum / runs;
  const double sd = std::sqrt(sum2 / runs - mean * mean);
  const double expected = std::sqrt(2.0 * travel) * sigma_w / 0.5;
  EXPECT_NEAR(mean, 0.0, 3.0 * expected / std::sqrt(runs));
  EXPECT_GT(sd, 0.6 * expected);
  EXPECT_LT(sd, 1.4 * expected);
}

TEST(Encoders, SlipPatchInflatesOdometricTravel) {
  auto sc = parse(tiny_scenario("", "",
                                R"("robot": {"slip_patches": [{"polygon": [[-1,-5],[30,-5],[30,5],[-1,5]],
       "left_slip": 0.1, "right_slip": 0.1}]})"));
  const DriveResult r = drive_straight(sc, 1, 10.0);
  EXPECT_NEAR(r.odo_travel * 0.9, r.true_travel, 0.02);
}

TEST(Physics, TurnsAtTheCommandedRate) {
  auto sc = parse(tiny_scenario());
  Simulator sim(sc, {});
  nav::SensorFrame f;
  for (int i = 0; i < 40; ++i) sim.cycle({0.5, 0.5}, &f);  // 1 s: the wheels ramp up
  const double theta1 = sim.truth()->pose.theta_rad;
  for (int i = 0; i < 40; ++i) sim.cycle({0.5, 0.5}, &f);
  const auto p = sim.truth()->pose;
  EXPECT_NEAR(p.theta_rad - theta1, 0.5, 0.01);  // nominal geometry: exact rate after the ramp
  EXPECT_GT(p.y_m, 0.2);
}

TEST(Truth, LateralErrorIsSignedLeftPositive) {
  auto sc = parse(tiny_scenario());
  Simulator sim(sc, {});
  sim.reset_pose({5.0, 0.4, 0.0});
  EXPECT_NEAR(sim.truth()->lateral_error_m, 0.4, 1e-9);
  EXPECT_NEAR(sim.truth()->along_m, 5.0, 1e-9);
  sim.reset_pose({6.0, -0.3, 0.0});
  EXPECT_NEAR(sim.truth()->lateral_error_m, -0.3, 1e-9);
}

TEST(Truth, WallStopsTheRobotAndFlagsCollision) {
  auto sc = parse(tiny_scenario(R"("walls": [{"points": [[2, -5], [2, 5]]}])"));
  Simulator sim(sc, {});
  nav::SensorFrame f;
  for (int i = 0; i < 200; ++i) sim.cycle({0.6, 0.0}, &f);
  EXPECT_TRUE(sim.truth()->collided);
  EXPECT_LT(sim.truth()->pose.x_m, 2.0);
}

}  // namespace
}  // namespace magnav::sim
