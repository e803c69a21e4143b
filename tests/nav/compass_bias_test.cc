// Extension dcs_recovery (nav/compass_bias.h): the compass bias learned along accepted scans, each
// check with a case that passes it and one that fails it.
#include "nav/compass_bias.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace magnav::nav {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kStep = 0.015;  // 0.6 m/s at 40 Hz

// Drives `travel_m` at heading `heading_rad` against the path; the compass reads the heading plus
// `bias_rad` (plus noise), the accepted scans the lateral offset (plus noise); `scans` false: the
// paper's LIDAR rule refuses every scan (people alongside).
void drive(CompassBiasEstimator& est, const CompassBiasOptions& o, double travel_m,
           double heading_rad, double bias_rad, double* offset_m, bool scans = true,
           std::mt19937* rng = nullptr, double compass_noise_rad = 0.0, double g_noise_m = 0.0) {
  std::normal_distribution<double> n01(0.0, 1.0);
  for (double s = 0.0; s < travel_m; s += kStep) {
    *offset_m += kStep * std::sin(heading_rad);
    const double cn = rng ? compass_noise_rad * n01(*rng) : 0.0;
    const double gn = rng ? g_noise_m * n01(*rng) : 0.0;
    est.update(kStep, heading_rad + bias_rad + cn, scans ? *offset_m + gn : kNaN, o);
  }
}

TEST(CompassBias, LearnsTheBiasOfARobotHeldOnThePath) {
  CompassBiasOptions o;
  CompassBiasEstimator est;
  est.reset();
  double off = 0.0;
  drive(est, o, 10.0, 0.0, 1.2 * kDeg, &off);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kLearning);  // half a window
  EXPECT_EQ(est.bias_rad(), 0.0);
  drive(est, o, 15.0, 0.0, 1.2 * kDeg, &off);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kActive) << to_string(est.telemetry().state);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, 1.2 * kDeg, 1e-9);
  // Applied: the learned bias faded over the travel since the last window (under one sample).
  const double since = est.telemetry().travel_since_learned_m;
  EXPECT_LT(since, o.sample_spacing_meters + kStep);
  EXPECT_NEAR(est.bias_rad(), 1.2 * kDeg * std::exp(-since / o.fade_length_meters), 1e-9);
}

// A core stepped at 10 Hz (0.06 m per step at 0.6 m/s) takes a sample every 0.24 m, not 0.2:
// the coverage is judged on the samples the window holds, so it learns all the same; and not
// before the window reaches back nearly its whole length.
TEST(CompassBias, LearnsAtTenHertzAsAtForty) {
  CompassBiasOptions o;
  CompassBiasEstimator est;
  est.reset();
  constexpr double kSlowStep = 0.06;
  int steps = 0;
  for (; steps * kSlowStep < 17.0; ++steps) est.update(kSlowStep, 0.8 * kDeg, 0.0, o);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kLearning) << "17 m of a 20 m window";
  for (; steps * kSlowStep < 30.0; ++steps) est.update(kSlowStep, 0.8 * kDeg, 0.0, o);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kActive) << to_string(est.telemetry().state);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, 0.8 * kDeg, 1e-9);
  EXPECT_NEAR(est.bias_rad(), 0.8 * kDeg, 0.01 * kDeg);  // faded by up to one sample's travel
  EXPECT_LT(est.telemetry().window_samples, 90) << "fewer samples than window / spacing";
}

TEST(CompassBias, TheRobotsOwnHeadingIsNotTakenForBias) {
  // Drifting left at 2 deg with a compass bias of -1 deg: the compass reads +1 deg, the offsets
  // rise 35 mm per metre; the bias is the -1 deg, not the +1 deg the compass shows.
  CompassBiasOptions o;
  CompassBiasEstimator est;
  est.reset();
  double off = -0.3;
  drive(est, o, 25.0, 2.0 * kDeg, -1.0 * kDeg, &off);
  ASSERT_EQ(est.telemetry().state, CompassBiasState::kActive);
  EXPECT_NEAR(est.telemetry().heading_rad, 2.0 * kDeg, 1e-6);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, -1.0 * kDeg, 1e-6);
}

TEST(CompassBias, NoisySensorsStillGiveTheBiasToATenthOfADegree) {
  CompassBiasOptions o;
  CompassBiasEstimator est;
  est.reset();
  std::mt19937 rng(7);
  double off = 0.0;
  // 0.5 deg compass noise and 3 cm window noise per sample, heading wandering about the path.
  for (int leg = 0; leg < 6; ++leg) {
    drive(est, o, 5.0, (leg % 2 ? 1.0 : -1.0) * kDeg, 0.8 * kDeg, &off, true, &rng, 0.5 * kDeg, 0.03);
  }
  ASSERT_EQ(est.telemetry().state, CompassBiasState::kActive);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, 0.8 * kDeg, 0.1 * kDeg);
}

TEST(CompassBias, HeldThroughAStretchWithoutScansAndRefusedWhenIrregular) {
  CompassBiasOptions o;
  o.fade_length_meters = 0.0;  // held unfaded (the fade: AHeldBiasFades... below)
  CompassBiasEstimator est;
  est.reset();
  double off = 0.0;
  drive(est, o, 25.0, 0.0, 1.0 * kDeg, &off);
  ASSERT_NEAR(est.bias_rad(), 1.0 * kDeg, 1e-9);
  // 40 m with the LIDAR refused: the bias is held.
  drive(est, o, 40.0, 0.0, 3.0 * kDeg, &off, false);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kHeld);
  EXPECT_NEAR(est.bias_rad(), 1.0 * kDeg, 1e-9);
  EXPECT_GT(est.telemetry().travel_since_learned_m, 37.0);  // 2 m in, coverage fell below 0.9
  // Accepted scans whose offsets jump 0.4 m every metre (a rack whose occupancy changed, within
  // the paper's 1 m): no heading can be read from them; the old bias is kept.
  for (int k = 0; k < 25; ++k) {
    double jump = (k % 2) ? 0.4 : 0.0;
    double o2 = jump;
    drive(est, o, 1.0, 0.0, 3.0 * kDeg, &o2);
  }
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kIrregular);
  EXPECT_GT(est.telemetry().fit_residual_m, o.max_fit_residual_meters);
  EXPECT_NEAR(est.bias_rad(), 1.0 * kDeg, 1e-9);
}

// 25 m of accepted scans with the compass `bias_deg` off, then `held_m` with every scan refused.
void learn_then_hold(CompassBiasEstimator& est, const CompassBiasOptions& o, double bias_deg,
                     double held_m, double* offset_m) {
  est.reset();
  drive(est, o, 25.0, 0.0, bias_deg * kDeg, offset_m);
  ASSERT_EQ(est.telemetry().state, CompassBiasState::kActive);
  drive(est, o, held_m, 0.0, 3.0 * kDeg, offset_m, false);
}

// With a fade length the held bias decays as exp(-travel since learned / length): a stale bias
// (learned where the compass read otherwise) counts for less the further the robot has gone; the
// learned value itself is kept and reported beside the applied one.
TEST(CompassBias, AHeldBiasFadesWithTravelWhenAFadeLengthIsSet) {
  CompassBiasOptions o;
  o.fade_length_meters = 50.0;
  CompassBiasEstimator est;
  double off = 0.0;
  ASSERT_NO_FATAL_FAILURE(learn_then_hold(est, o, 1.0, 50.0, &off));
  const double since = est.telemetry().travel_since_learned_m;
  ASSERT_GT(since, 45.0);
  EXPECT_NEAR(est.bias_rad(), 1.0 * kDeg * std::exp(-since / 50.0), 1e-9);
  EXPECT_NEAR(est.telemetry().bias_rad, est.bias_rad(), 1e-12);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, 1.0 * kDeg, 1e-9);
  // Back on accepted scans, the new window's bias is adopted at full weight.
  drive(est, o, 25.0, 0.0, 2.0 * kDeg, &off);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kActive);
  EXPECT_NEAR(est.telemetry().learned_bias_rad, 2.0 * kDeg, 1e-9);
  EXPECT_NEAR(est.bias_rad(),
              2.0 * kDeg * std::exp(-est.telemetry().travel_since_learned_m / o.fade_length_meters), 1e-12);
  // Without a fade length the same stretch holds it unchanged.
  CompassBiasOptions held;
  held.fade_length_meters = 0.0;
  double off2 = 0.0;
  ASSERT_NO_FATAL_FAILURE(learn_then_hold(est, held, 1.0, 50.0, &off2));
  EXPECT_NEAR(est.bias_rad(), 1.0 * kDeg, 1e-9);
}

TEST(CompassBias, ABiasBeyondTheBoundIsNotAdopted) {
  CompassBiasOptions o;
  CompassBiasEstimator est;
  est.reset();
  double off = 0.0;
  drive(est, o, 25.0, 0.0, 8.0 * kDeg, &off);  // a steel van beside the sensor, not a day's bias
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kTooLarge);
  EXPECT_EQ(est.bias_rad(), 0.0);
  EXPECT_NEAR(est.telemetry().window_bias_rad, 8.0 * kDeg, 1e-9);
}

TEST(CompassBias, DisabledMeansOffAndNoBias) {
  CompassBiasOptions o;
  o.enabled = false;
  CompassBiasEstimator est;
  est.reset();
  double off = 0.0;
  drive(est, o, 25.0, 0.0, 1.0 * kDeg, &off);
  EXPECT_EQ(est.telemetry().state, CompassBiasState::kOff);
  EXPECT_EQ(est.bias_rad(), 0.0);
}

}  // namespace
}  // namespace magnav::nav
