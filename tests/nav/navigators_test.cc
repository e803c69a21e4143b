// The paper's equations (method.md §5-6, eqs. 1-6) against hand-computed values, signs included.
// Default gains: k_theta = 1.5 /s, k_lat = 0.6 rad/m, max correction 0.5 rad, max omega 0.8.
#include "nav/navigators.h"

#include <gtest/gtest.h>

#include "nav/arbiter.h"

namespace magnav::nav {
namespace {

NavigatorInputs straight() {
  NavigatorInputs in;
  in.evidence.theta_n_rad = 0.0;
  in.evidence.theta_t_rad = 0.0;
  in.evidence.theta_y_n_rad = 0.3;
  in.evidence.theta_y_t_rad = 0.3;
  in.evidence.left.g_n_m = 2.0;
  in.evidence.left.g_t_m = 2.0;
  in.evidence.right.g_n_m = 3.0;
  in.evidence.right.g_t_m = 3.0;
  in.evidence.left.gain = in.evidence.right.gain = 1.0;  // the paper's: no front-edge clipping
  return in;
}

const ControlOptions kC{};

TEST(Equation1Odometry, HeadingErrorThetaNMinusThetaT) {
  NavigatorInputs in = straight();
  in.evidence.theta_n_rad = 0.2;
  in.evidence.theta_t_rad = 0.1;  // robot points 0.1 rad right of the path: turn left (omega > 0)
  const NavigatorOutput o = odometry_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 0.1, 1e-12);
  EXPECT_NEAR(o.omega_radps, 1.5 * 0.1, 1e-12);
  EXPECT_TRUE(std::isnan(o.lateral_offset_m));  // heading only: no lateral information
  // Lateral readings do not change it.
  in.evidence.left.g_t_m = 1.0;
  EXPECT_NEAR(odometry_navigator(in, kC).omega_radps, 0.15, 1e-12);
}

TEST(Equation1Odometry, WrapsAcrossPi) {
  NavigatorInputs in = straight();
  in.evidence.theta_n_rad = 3.1;
  in.evidence.theta_t_rad = -3.1;  // 0.0832 rad apart across the wrap: robot is left of the heading
  const NavigatorOutput o = odometry_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 6.2 - 2 * M_PI, 1e-12);
  EXPECT_NEAR(o.omega_radps, 1.5 * (6.2 - 2 * M_PI), 1e-12);
  EXPECT_LT(o.omega_radps, 0.0);
}

TEST(Equation2Geometric, BothWindowsRobotLeftOfPath) {
  NavigatorInputs in = straight();
  in.evidence.left.g_t_m = 1.6;  // 0.4 m nearer the left wall than taught ...
  in.evidence.right.g_t_m = 3.4;  // ... and 0.4 m farther from the right one: 0.4 m left
  const NavigatorOutput o = geometric_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 0.4, 1e-12);  // gl_n - gl_t
  EXPECT_NEAR(o.deflection[1], 0.4, 1e-12);  // gr_t - gr_n
  EXPECT_NEAR(o.deflection[2], 0.0, 1e-12);  // theta_n - theta_t
  EXPECT_NEAR(o.lateral_offset_m, 0.4, 1e-12);
  EXPECT_NEAR(o.omega_radps, 1.5 * (-0.6 * 0.4), 1e-12);  // -0.36: turn right
}

TEST(Equation2Geometric, OneSideAbsentUsesTheOther) {
  NavigatorInputs in = straight();
  in.evidence.left.g_n_m = kNaN;
  in.evidence.left.g_t_m = kNaN;
  in.evidence.right.g_t_m = 2.7;  // 0.3 m nearer the right wall: right of the path, turn left
  in.evidence.theta_t_rad = -0.1;
  const NavigatorOutput o = geometric_navigator(in, kC);
  EXPECT_TRUE(std::isnan(o.deflection[0]));
  EXPECT_NEAR(o.deflection[1], -0.3, 1e-12);
  EXPECT_NEAR(o.deflection[2], 0.1, 1e-12);
  EXPECT_NEAR(o.lateral_offset_m, -0.3, 1e-12);
  EXPECT_NEAR(o.omega_radps, 1.5 * (0.1 + 0.18), 1e-12);
}

TEST(Equation2Geometric, DisagreeingWindowsAverage) {
  NavigatorInputs in = straight();
  in.evidence.left.g_t_m = 1.8;  // says 0.2 m left
  in.evidence.right.g_t_m = 3.4;  // says 0.4 m left
  EXPECT_NEAR(geometric_navigator(in, kC).lateral_offset_m, 0.3, 1e-12);
}

TEST(Equation2Geometric, FrontEdgeGainsScaleEachSide) {
  // nav/README.md "The front edge": a side's offset is its difference over its gain; gain 0 drops
  // the side. The deflection stays the paper's differences.
  NavigatorInputs in = straight();
  in.evidence.left.g_t_m = 1.8;   // 0.2 m, read through a front edge with gain 0.5: 0.4 m left
  in.evidence.right.g_t_m = 3.4;   // 0.4 m left
  in.evidence.left.gain = 0.5;
  NavigatorOutput o = geometric_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 0.2, 1e-12);
  EXPECT_NEAR(o.lateral_offset_m, 0.4, 1e-12);
  in.evidence.left.gain = 0.0;
  in.evidence.right.gain = 0.8;
  o = mnpc_navigator(in, kC);
  EXPECT_NEAR(o.lateral_offset_m, 0.5, 1e-12);
  in.evidence.right.gain = 0.0;
  EXPECT_TRUE(std::isnan(geometric_navigator(in, kC).lateral_offset_m));
}

TEST(Equation2Geometric, NoWindowNoOffset) {
  NavigatorInputs in = straight();
  in.evidence.left.g_n_m = in.evidence.left.g_t_m = kNaN;
  in.evidence.right.g_n_m = in.evidence.right.g_t_m = kNaN;
  in.evidence.theta_t_rad = 0.05;
  const NavigatorOutput o = geometric_navigator(in, kC);
  EXPECT_TRUE(std::isnan(o.lateral_offset_m));
  EXPECT_NEAR(o.omega_radps, 1.5 * -0.05, 1e-12);
}

TEST(Equation3Magnetic, AzimuthDifference) {
  NavigatorInputs in = straight();
  in.evidence.theta_y_n_rad = 0.5;
  in.evidence.theta_y_t_rad = 0.3;  // the compass reads 0.2 rad less than taught: turn left
  in.evidence.left.g_t_m = 0.5;         // lateral readings are not used
  const NavigatorOutput o = magnetic_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 0.2, 1e-12);
  EXPECT_NEAR(o.omega_radps, 0.3, 1e-12);
  EXPECT_TRUE(std::isnan(o.lateral_offset_m));
  in.evidence.theta_y_n_rad = -3.0;
  in.evidence.theta_y_t_rad = 3.0;  // across the wrap: 0.283 rad
  EXPECT_NEAR(magnetic_navigator(in, kC).deflection[0], 2 * M_PI - 6.0, 1e-12);
}

TEST(Equation4Mnpc, AzimuthPlusLateral) {
  NavigatorInputs in = straight();
  in.evidence.theta_y_n_rad = 0.5;
  in.evidence.theta_y_t_rad = 0.3;
  in.evidence.left.g_t_m = 1.6;
  in.evidence.right.g_t_m = 3.4;
  in.evidence.theta_t_rad = 1.0;  // the odometric heading is not used by MNPC
  const NavigatorOutput o = mnpc_navigator(in, kC);
  EXPECT_NEAR(o.deflection[0], 0.2, 1e-12);
  EXPECT_NEAR(o.deflection[1], 0.4, 1e-12);
  EXPECT_NEAR(o.deflection[2], 0.4, 1e-12);
  EXPECT_NEAR(o.omega_radps, 1.5 * (0.2 - 0.24), 1e-12);  // -0.06
}

TEST(ControlLaw, ClampsCorrectionAndOmega) {
  EXPECT_NEAR(control_law(0.0, 2.0, kC), 1.5 * -0.5, 1e-12);  // correction clamped to 0.5 rad
  EXPECT_NEAR(control_law(0.0, -2.0, kC), 1.5 * 0.5, 1e-12);
  EXPECT_NEAR(control_law(1.0, 0.0, kC), 0.8, 1e-12);  // omega clamped to 0.8 rad/s
  EXPECT_NEAR(control_law(-1.0, kNaN, kC), -0.8, 1e-12);
  EXPECT_EQ(control_law(kNaN, 0.0, kC), 0.0);  // no heading error: no command, never NaN
}

TEST(ControlLaw, IntegralTermIsClampedAndHeldWithoutLateralInformation) {
  // k_i 0.03 rad/m^2: an integral of 1 m*m (robot left of the path) asks 0.03 rad to the right.
  EXPECT_NEAR(integral_correction(1.0, kC), -0.03, 1e-12);
  EXPECT_NEAR(integral_correction(-100.0, kC), 0.05, 1e-12);  // clamped to 0.05 rad
  EXPECT_EQ(integral_correction(kNaN, kC), 0.0);
  // It adds to the proportional correction, and it still acts where no window sees anything.
  EXPECT_NEAR(control_law(0.0, 0.1, kC, 0.0, -0.03), 1.5 * (-0.06 - 0.03), 1e-12);
  EXPECT_NEAR(control_law(0.0, kNaN, kC, 0.0, -0.03), 1.5 * -0.03, 1e-12);
  NavigatorInputs in = straight();
  in.lateral_integral_m2 = 1.0;
  EXPECT_NEAR(mnpc_navigator(in, kC).integral_correction_rad, -0.03, 1e-12);
  EXPECT_NEAR(geometric_navigator(in, kC).integral_correction_rad, -0.03, 1e-12);
  EXPECT_EQ(magnetic_navigator(in, kC).integral_correction_rad, 0.0);  // heading only: no integral
  EXPECT_EQ(odometry_navigator(in, kC).integral_correction_rad, 0.0);
  ControlOptions p_only;
  p_only.lateral_integral_gain_rad_per_square_meter = 0.0;
  EXPECT_EQ(integral_correction(5.0, p_only), 0.0);
}

// Eq. 5: LIDAR reliable iff |gl_n - gl_t| <= 1.0 m and |gr_t - gr_n| <= 1.0 m.
TEST(Equation5LidarReliability, Threshold) {
  ArbiterOptions o;
  Evidence in;
  in.left.g_n_m = 2.0;
  in.right.g_n_m = 3.0;
  in.right.g_t_m = 3.0;
  in.bz_n_gauss = in.bz_t_gauss = 0.45;
  in.odometry_age_s = in.magnetometer_age_s = in.lidar_age_s = 0.0;
  in.left.g_t_m = 2.99;
  ArbiterAssessment a = assess(in, o);
  EXPECT_TRUE(a.lidar_reliable);
  EXPECT_NEAR(a.dgl_m, 0.99, 1e-12);
  in.left.g_t_m = 3.01;
  a = assess(in, o);
  EXPECT_FALSE(a.lidar_reliable);
  const Eligibility& g = a.navigators[static_cast<int>(NavigatorId::kGeometric)];
  EXPECT_EQ(g.why_not, IneligibleReason::kLidarLeftDifference);
  EXPECT_NEAR(g.value, 1.01, 1e-12);
  EXPECT_EQ(g.threshold, 1.0);
  in.left.g_t_m = 2.0;
  in.right.g_t_m = 1.9;
  a = assess(in, o);
  EXPECT_EQ(a.navigators[static_cast<int>(NavigatorId::kMnpc)].why_not,
            IneligibleReason::kLidarRightDifference);
  in.right.g_t_m = kNaN;  // present in the map, absent in the scan: counts as > threshold
  a = assess(in, o);
  EXPECT_EQ(a.navigators[static_cast<int>(NavigatorId::kGeometric)].why_not,
            IneligibleReason::kLidarRightPresence);
  in.right.g_n_m = kNaN;  // absent on both: reliable, no offset
  EXPECT_TRUE(assess(in, o).lidar_reliable);
}

// Eq. 6: pm = 1 - |bz_n - bz_t| / bmax, unreliable when pm < 0.998 (bmax = 1 G).
TEST(Equation6MagneticReliability, Pm) {
  ArbiterOptions o;
  Evidence in;
  in.left.g_n_m = in.left.g_t_m = 2.0;
  in.right.g_n_m = in.right.g_t_m = 3.0;
  in.odometry_age_s = in.magnetometer_age_s = in.lidar_age_s = 0.0;
  in.bz_n_gauss = 0.45;
  in.bz_t_gauss = 0.4515;
  ArbiterAssessment a = assess(in, o);
  EXPECT_NEAR(a.pm, 0.9985, 1e-12);
  EXPECT_TRUE(a.magnetometer_reliable);
  in.bz_t_gauss = 0.4475;
  a = assess(in, o);
  EXPECT_NEAR(a.pm, 0.9975, 1e-12);
  EXPECT_FALSE(a.magnetometer_reliable);
  const Eligibility& m = a.navigators[static_cast<int>(NavigatorId::kMagnetic)];
  EXPECT_EQ(m.why_not, IneligibleReason::kMagnetometerPm);
  EXPECT_NEAR(m.value, 0.9975, 1e-12);
  EXPECT_EQ(m.threshold, 0.998);
  // Priorities: p_i = alpha_i if reliable, else 0.
  EXPECT_EQ(a.priority[static_cast<int>(NavigatorId::kMagnetic)], 0.0);
  EXPECT_EQ(a.priority[static_cast<int>(NavigatorId::kMnpc)], 0.0);
  EXPECT_EQ(a.priority[static_cast<int>(NavigatorId::kGeometric)], o.alpha_geometric);
  EXPECT_EQ(highest_priority(a), static_cast<std::uint8_t>(NavigatorId::kGeometric));
}

TEST(Hysteresis, FastDownSlowUp) {
  ArbiterOptions o;
  Evidence in;
  in.left.g_n_m = in.left.g_t_m = 2.0;
  in.right.g_n_m = in.right.g_t_m = 3.0;
  in.bz_n_gauss = in.bz_t_gauss = 0.45;
  in.odometry_age_s = in.magnetometer_age_s = in.lidar_age_s = 0.0;
  const ArbiterAssessment all = assess(in, o);
  const auto mnpc = static_cast<std::uint8_t>(NavigatorId::kMnpc);
  const auto magnetic = static_cast<std::uint8_t>(NavigatorId::kMagnetic);
  std::array<double, kNavigatorCount> since{10, 10, 10, 0.2};  // MNPC eligible for 0.2 s only
  // Magnetic drives; MNPC came back 0.2 s ago (< 0.5 s dwell): magnetic keeps driving.
  EXPECT_EQ(hysteresis_winner(all, magnetic, since, 0.5), magnetic);
  since[3] = 0.5;
  EXPECT_EQ(hysteresis_winner(all, magnetic, since, 0.5), mnpc);
  // MNPC drives and LIDAR drops out: switch at once, no dwell.
  in.left.g_t_m = 4.0;
  const ArbiterAssessment no_lidar = assess(in, o);
  since[3] = 0.0;
  EXPECT_EQ(hysteresis_winner(no_lidar, mnpc, since, 0.5), magnetic);
}

}  // namespace
}  // namespace magnav::nav
