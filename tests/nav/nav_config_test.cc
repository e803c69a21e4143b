// config/magnav.json's "nav" section (all but the localizer block, which
// tests/nav/localizer/localizer_config_test.cc checks) equals the NavOptions defaults key by key,
// and the loader is strict: unknown keys, out-of-range values and a wrong alpha order are errors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "server/config/config.h"
#include "tests/nav/config_error.h"

namespace magnav::config {
namespace {

TEST(NavConfig, ShippedFileEqualsDefaults) {
  const Config c = load_config_file(MAGNAV_SOURCE_DIR "/config/magnav.json");
  const nav::NavOptions d;
  const nav::NavOptions& n = c.nav;
#define MAGNAV_EXPECT_FIELD(f) EXPECT_NEAR(n.f, d.f, 1e-12) << #f
  MAGNAV_EXPECT_FIELD(lateral.range_meters);
  MAGNAV_EXPECT_FIELD(lateral.angle_radians);
  MAGNAV_EXPECT_FIELD(lateral.front_edge_fit_meters);
  MAGNAV_EXPECT_FIELD(lateral.front_edge_min_gain);
  MAGNAV_EXPECT_FIELD(obstacle.box_length_meters);
  MAGNAV_EXPECT_FIELD(obstacle.box_width_meters);
  MAGNAV_EXPECT_FIELD(obstacle.min_range_meters);
  MAGNAV_EXPECT_FIELD(obstacle.min_points);
  MAGNAV_EXPECT_FIELD(obstacle.clear_time_seconds);
  MAGNAV_EXPECT_FIELD(arbiter.lidar_difference_threshold_meters);
  MAGNAV_EXPECT_FIELD(arbiter.bmax_gauss);
  MAGNAV_EXPECT_FIELD(arbiter.pm_threshold);
  MAGNAV_EXPECT_FIELD(arbiter.alpha_mnpc);
  MAGNAV_EXPECT_FIELD(arbiter.alpha_magnetic);
  MAGNAV_EXPECT_FIELD(arbiter.alpha_geometric);
  MAGNAV_EXPECT_FIELD(arbiter.alpha_odometry);
  MAGNAV_EXPECT_FIELD(arbiter.magnetometer_timeout_seconds);
  MAGNAV_EXPECT_FIELD(arbiter.lidar_timeout_seconds);
  MAGNAV_EXPECT_FIELD(arbiter.odometry_timeout_seconds);
  MAGNAV_EXPECT_FIELD(arbiter.hysteresis_dwell_seconds);
  MAGNAV_EXPECT_FIELD(arbiter.absent_window_is_beyond_range);
  MAGNAV_EXPECT_FIELD(control.speed_mps);
  MAGNAV_EXPECT_FIELD(control.heading_gain_per_second);
  MAGNAV_EXPECT_FIELD(control.lateral_gain_rad_per_meter);
  MAGNAV_EXPECT_FIELD(control.max_lateral_correction_rad);
  MAGNAV_EXPECT_FIELD(control.max_omega_radps);
  MAGNAV_EXPECT_FIELD(control.max_omega_rate_radps2);
  MAGNAV_EXPECT_FIELD(control.curvature_feedforward_gain);
  MAGNAV_EXPECT_FIELD(control.curvature_preview_meters);
  MAGNAV_EXPECT_FIELD(control.curvature_half_window_meters);
  MAGNAV_EXPECT_FIELD(control.lateral_integral_gain_rad_per_square_meter);
  MAGNAV_EXPECT_FIELD(control.max_lateral_integral_correction_rad);
  MAGNAV_EXPECT_FIELD(compass_check.min_turn_radians);
  MAGNAV_EXPECT_FIELD(compass_check.step_meters);
  MAGNAV_EXPECT_FIELD(compass_check.min_step_turn_radians);
  MAGNAV_EXPECT_FIELD(compass_check.max_step_turn_radians);
  MAGNAV_EXPECT_FIELD(compass_check.min_azimuth_turn_per_heading_turn);
  MAGNAV_EXPECT_FIELD(recovery.sample_spacing_meters);
  MAGNAV_EXPECT_FIELD(recovery.window_meters);
  MAGNAV_EXPECT_FIELD(recovery.min_coverage_fraction);
  MAGNAV_EXPECT_FIELD(recovery.max_spread_meters);
  MAGNAV_EXPECT_FIELD(recovery.max_side_disagreement_meters);
  MAGNAV_EXPECT_FIELD(recovery.max_offset_meters);
  MAGNAV_EXPECT_FIELD(recovery.max_drift_meters_per_meter);
  MAGNAV_EXPECT_FIELD(recovery.drift_margin_meters);
  MAGNAV_EXPECT_FIELD(compass_bias.sample_spacing_meters);
  MAGNAV_EXPECT_FIELD(compass_bias.window_meters);
  MAGNAV_EXPECT_FIELD(compass_bias.min_coverage_fraction);
  MAGNAV_EXPECT_FIELD(compass_bias.max_fit_residual_meters);
  MAGNAV_EXPECT_FIELD(compass_bias.max_bias_radians);
  MAGNAV_EXPECT_FIELD(compass_bias.fade_length_meters);
  MAGNAV_EXPECT_FIELD(dynamic_returns.store_spacing_meters);
  MAGNAV_EXPECT_FIELD(dynamic_returns.reference_travel_meters);
  MAGNAV_EXPECT_FIELD(dynamic_returns.max_reference_travel_meters);
  MAGNAV_EXPECT_FIELD(dynamic_returns.see_through_margin_meters);
  MAGNAV_EXPECT_FIELD(dynamic_returns.max_check_range_meters);
  MAGNAV_EXPECT_FIELD(lidar_forward_offset_meters);
  MAGNAV_EXPECT_FIELD(wheel_base_meters);
  MAGNAV_EXPECT_FIELD(expected_beam_count);
  MAGNAV_EXPECT_FIELD(route_end_tolerance_meters);
#undef MAGNAV_EXPECT_FIELD
  EXPECT_EQ(n.lateral.frame, d.lateral.frame);
  EXPECT_EQ(n.lateral.front_edge_correction, d.lateral.front_edge_correction);
  EXPECT_EQ(n.recovery.allow_one_side, d.recovery.allow_one_side);
  EXPECT_EQ(n.compass_bias.enabled, d.compass_bias.enabled);
  EXPECT_EQ(n.compass_bias.apply_to_mnpc, d.compass_bias.apply_to_mnpc);
  EXPECT_EQ(n.dynamic_returns.enabled, d.dynamic_returns.enabled);
  EXPECT_EQ(n.dynamic_returns.reference_count, d.dynamic_returns.reference_count);
  // The paper's fixed values (method.md §3, §6).
  EXPECT_EQ(n.arbiter.lidar_difference_threshold_meters, 1.0);
  EXPECT_EQ(n.arbiter.pm_threshold, 0.998);
  EXPECT_EQ(n.arbiter.bmax_gauss, 1.0);
  EXPECT_NEAR(n.lateral.angle_radians, 30.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(n.lateral.range_meters, 6.0);
}

using testing::error_of;

TEST(NavConfig, StrictErrorsNameTheKey) {
  EXPECT_NE(error_of(R"({"nav": {"dynamic_returns": {"reference_count": 0}}})")
                .find("nav.dynamic_returns.reference_count"),
            std::string::npos);
  // Three references 1 m apart need a held scan between 3 m and the maximum: 3.0 is refused.
  EXPECT_NE(error_of(R"({"nav": {"dynamic_returns": {"reference_count": 3,
                                                      "max_reference_travel_meters": 3.0}}})")
                .find("reference_count x reference_travel_meters"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"nav": {"dynamic_returns": {"reference_count": 2,
                                                      "reference_travel_meters": 0.0}}})")
                .find("nav.dynamic_returns.reference_count"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"nav": {"control": {"speed": 0.6}}})").find("nav.control.speed"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"nav": {"control": {"curvature_feedforward_gain": 3}}})")
                .find("nav.control.curvature_feedforward_gain"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"nav": {"arbiter": {"pm_threshold": 1.5}}})").find("pm_threshold"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"nav": {"arbiter": {"alpha_odometry": 5}}})").find("order"),
            std::string::npos);
  EXPECT_EQ(error_of(R"({"nav": {"control": {"curvature_feedforward_gain": 0}}})"), "");
}

TEST(NavConfig, WindowAngleIsDegreesInTheFile) {
  const Config c =
      parse_config(nlohmann::json::parse(R"({"nav": {"lateral_window": {"angle_degrees": 45}}})"),
                   "test");
  EXPECT_NEAR(c.nav.lateral.angle_radians, M_PI / 4.0, 1e-12);
}

TEST(NavConfig, WindowFrameIsRobotRouteOrNode) {
  auto frame_of = [](const char* text) {
    return parse_config(nlohmann::json::parse(text), "test").nav.lateral.frame;
  };
  EXPECT_EQ(frame_of(R"({"nav": {"lateral_window": {"frame": "robot"}}})"), nav::LateralFrame::kRobot);
  EXPECT_EQ(frame_of(R"({"nav": {"lateral_window": {"frame": "route"}}})"), nav::LateralFrame::kRoute);
  EXPECT_EQ(frame_of(R"({"nav": {"lateral_window": {"frame": "node"}}})"), nav::LateralFrame::kNode);
  EXPECT_EQ(frame_of(R"({"nav": {}})"), nav::LateralFrame::kNode);  // the default
  const std::string e = error_of(R"({"nav": {"lateral_window": {"frame": "world"}}})");
  EXPECT_NE(e.find("nav.lateral_window.frame"), std::string::npos) << e;
  EXPECT_NE(e.find("\"world\""), std::string::npos) << e;
  EXPECT_NE(e.find("\"node\""), std::string::npos) << e;  // names what it may be
  EXPECT_NE(error_of(R"({"nav": {"lateral_window": {"frame": 1}}})").find("frame"), std::string::npos);
}

TEST(NavConfig, FrontEdgeCorrection) {
  const auto lateral = [](const char* text) {
    return parse_config(nlohmann::json::parse(text), "test").nav.lateral;
  };
  const auto d = lateral(R"({"nav": {}})");
  EXPECT_TRUE(d.front_edge_correction);
  const auto o = lateral(R"({"nav": {"lateral_window": {"front_edge_correction": false,
      "front_edge_fit_meters": 0.5, "front_edge_min_gain": 0.4}}})");
  EXPECT_FALSE(o.front_edge_correction);
  EXPECT_EQ(o.front_edge_fit_meters, 0.5);
  EXPECT_EQ(o.front_edge_min_gain, 0.4);
  std::string e = error_of(R"({"nav": {"lateral_window": {"front_edge_correction": 1}}})");
  EXPECT_NE(e.find("nav.lateral_window.front_edge_correction"), std::string::npos) << e;
  EXPECT_NE(e.find("true or false"), std::string::npos) << e;
  e = error_of(R"({"nav": {"lateral_window": {"front_edge_min_gain": 0}}})");
  EXPECT_NE(e.find("nav.lateral_window.front_edge_min_gain"), std::string::npos) << e;
  e = error_of(R"({"nav": {"lateral_window": {"front_edge_fit_m": 0.3}}})");
  EXPECT_NE(e.find("nav.lateral_window.front_edge_fit_m"), std::string::npos) << e;
}

TEST(NavConfig, RecoveryWindowMustFitItsSampleBuffer) {
  const std::string e = testing::error_of(
      R"({"nav": {"recovery": {"window_meters": 30.0, "sample_spacing_meters": 0.2}}})");
  EXPECT_NE(e.find("nav.recovery.window_meters"), std::string::npos) << e;
  EXPECT_NE(e.find("128 samples"), std::string::npos) << e;
  EXPECT_NE(testing::error_of(R"({"nav": {"recovery": {"window_m": 3.0}}})").find("nav.recovery.window_m"),
            std::string::npos);
}

TEST(NavConfig, CompassCheckStepBoundsMustLeaveSomethingToCount) {
  const std::string e = testing::error_of(
      R"({"nav": {"compass_check": {"min_step_turn_degrees": 130, "max_step_turn_degrees": 120}}})");
  EXPECT_NE(e.find("nav.compass_check.min_step_turn_degrees"), std::string::npos) << e;
}

}  // namespace
}  // namespace magnav::config
