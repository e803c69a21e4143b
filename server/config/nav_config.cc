// The "nav" section of config/magnav.json into nav::NavOptions. Angles are degrees here, at the
// edge, and radians inside the core.
#include "server/config/config.h"

#include "nav/telemetry.h"

namespace magnav::config {

namespace {

// "lateral_window": the side windows.
void read_lateral_window(StrictObject& o, nav::NavOptions& n) {
  auto w = o.child("lateral_window");
  w.number("range_meters", n.lateral.range_meters, 0.1, 30.0);
  w.degrees_as_radians("angle_degrees", n.lateral.angle_radians, 1.0, 90.0);
  if (w.has("frame")) {
    std::string frame;
    w.string("frame", frame);
    if (!nav::parse_lateral_frame(frame, &n.lateral.frame)) {
      w.fail("frame", "must be \"robot\", \"route\" or \"node\", not \"" + frame + "\"");
    }
  }
  w.boolean("front_edge_correction", n.lateral.front_edge_correction);
  w.number("front_edge_fit_meters", n.lateral.front_edge_fit_meters, 0.01, 5.0);
  // At most 5x a difference: below 0.2 a wrong match would be amplified more.
  w.number("front_edge_min_gain", n.lateral.front_edge_min_gain, 0.2, 1.0);
  w.finish();
}

// "obstacle": the stop box.
void read_obstacle(StrictObject& o, nav::NavOptions& n) {
  auto b = o.child("obstacle");
  b.number("box_length_meters", n.obstacle.box_length_meters, 0.05, 10.0);
  b.number("box_width_meters", n.obstacle.box_width_meters, 0.05, 10.0);
  b.number("min_range_meters", n.obstacle.min_range_meters, 0.0, 5.0);
  b.integer("min_points", n.obstacle.min_points, 1, 1000);
  b.number("clear_time_seconds", n.obstacle.clear_time_seconds, 0.0, 60.0);
  b.finish();
}

// "arbiter": the arbiter; its alphas keep the paper's order.
void read_arbiter(StrictObject& o, nav::NavOptions& n) {
  auto a = o.child("arbiter");
  a.number("lidar_difference_threshold_meters", n.arbiter.lidar_difference_threshold_meters, 0.0, 100.0);
  a.number("bmax_gauss", n.arbiter.bmax_gauss, 1e-6, 100.0);
  a.number("pm_threshold", n.arbiter.pm_threshold, 0.0, 1.0);
  a.number("alpha_mnpc", n.arbiter.alpha_mnpc, 1e-9, 1e9);
  a.number("alpha_magnetic", n.arbiter.alpha_magnetic, 1e-9, 1e9);
  a.number("alpha_geometric", n.arbiter.alpha_geometric, 1e-9, 1e9);
  a.number("alpha_odometry", n.arbiter.alpha_odometry, 1e-9, 1e9);
  a.number("magnetometer_timeout_seconds", n.arbiter.magnetometer_timeout_seconds, 0.001, 60.0);
  a.number("lidar_timeout_seconds", n.arbiter.lidar_timeout_seconds, 0.001, 60.0);
  a.number("odometry_timeout_seconds", n.arbiter.odometry_timeout_seconds, 0.001, 60.0);
  a.number("hysteresis_dwell_seconds", n.arbiter.hysteresis_dwell_seconds, 0.0, 60.0);
  a.boolean("absent_window_is_beyond_range", n.arbiter.absent_window_is_beyond_range);
  a.finish();
  if (!(n.arbiter.alpha_mnpc > n.arbiter.alpha_magnetic &&
        n.arbiter.alpha_magnetic > n.arbiter.alpha_geometric &&
        n.arbiter.alpha_geometric > n.arbiter.alpha_odometry)) {
    o.fail("arbiter", "alphas must keep the paper's order mnpc > magnetic > geometric > odometry");
  }
}

// "control": the path controller.
void read_control(StrictObject& o, nav::NavOptions& n) {
  auto c = o.child("control");
  c.number("speed_mps", n.control.speed_mps, 0.0, 5.0);
  c.number("heading_gain_per_second", n.control.heading_gain_per_second, 0.0, 100.0);
  c.number("lateral_gain_rad_per_meter", n.control.lateral_gain_rad_per_meter, 0.0, 100.0);
  c.number("max_lateral_correction_rad", n.control.max_lateral_correction_rad, 0.0, 1.6);
  c.number("max_omega_radps", n.control.max_omega_radps, 0.0, 20.0);
  c.number("max_omega_rate_radps2", n.control.max_omega_rate_radps2, 0.0, 1000.0);
  c.number("curvature_feedforward_gain", n.control.curvature_feedforward_gain, 0.0, 2.0);
  c.number("curvature_preview_meters", n.control.curvature_preview_meters, 0.0, 5.0);
  c.number("curvature_half_window_meters", n.control.curvature_half_window_meters, 0.05, 5.0);
  c.number("lateral_integral_gain_rad_per_square_meter",
           n.control.lateral_integral_gain_rad_per_square_meter, 0.0, 10.0);
  c.number("max_lateral_integral_correction_rad", n.control.max_lateral_integral_correction_rad, 0.0, 0.5);
  c.finish();
}

// "localizer": the along-track localizer and its gate.
void read_localizer(StrictObject& o, nav::NavOptions& n) {
  auto l = o.child("localizer");
  l.number("grid_resolution_meters", n.localizer.grid_resolution_meters, 0.001, 1.0);
  l.number("window_half_width_meters", n.localizer.window_half_width_meters, 0.1, 100.0);
  l.number("initial_sigma_meters", n.localizer.initial_sigma_meters, 0.0, 100.0);
  l.number("odometry_scale_sigma", n.localizer.odometry_scale_sigma, 0.0, 1.0);
  l.number("odometry_scale_sigma_floor", n.localizer.odometry_scale_sigma_floor, 0.0, 1.0);
  l.number("odometry_noise_sigma_meters", n.localizer.odometry_noise_sigma_meters, 0.0, 1.0);
  l.number("bz_sigma_gauss", n.localizer.bz_sigma_gauss, 1e-6, 1.0);
  l.number("bz_noise_adaptation_rate", n.localizer.bz_noise_adaptation_rate, 0.0, 1.0);
  l.number("bz_bias_adaptation_rate", n.localizer.bz_bias_adaptation_rate, 0.0, 1.0);
  l.number("bz_bias_max_gauss", n.localizer.bz_bias_max_gauss, 0.0, 1.0);
  l.number("bz_outlier_probability", n.localizer.bz_outlier_probability, 1e-6, 1.0);
  l.number("min_motion_for_update_meters", n.localizer.min_motion_for_update_meters, 0.0, 10.0);
  l.number("fix_sigma_meters", n.localizer.fix_sigma_meters, 0.0, 10.0);
  l.number("fix_min_spacing_meters", n.localizer.fix_min_spacing_meters, 0.01, 1000.0);
  l.number("scale_memory_meters", n.localizer.scale_memory_meters, 1.0, 1e6);
  l.number("scale_min_baseline_meters", n.localizer.scale_min_baseline_meters, 0.1, 1e5);
  l.number("max_scale_correction", n.localizer.max_scale_correction, 0.0, 0.5);
  l.number("heading_correction_gain", n.localizer.heading_correction_gain, 0.0, 1.0);
  l.number("stable_field_pm_threshold", n.localizer.stable_field_pm_threshold, 0.0, 1.0);
  l.degrees_as_radians("stable_azimuth_variation_degrees",
                       n.localizer.stable_azimuth_variation_radians, 0.0, 180.0);
  l.number("confidence_sigma_meters", n.localizer.confidence_sigma_meters, 1e-3, 100.0);
  l.boolean("gate_enabled", n.localizer.gate_enabled);
  l.number("gate_max_sigma_meters", n.localizer.gate_max_sigma_meters, 0.0, 100.0);
  l.number("gate_peak_half_width_meters", n.localizer.gate_peak_half_width_meters, 0.0, 10.0);
  l.number("gate_min_peak_mass_fraction", n.localizer.gate_min_peak_mass_fraction, 0.0, 1.0);
  l.number("gate_max_innovation_sigmas", n.localizer.gate_max_innovation_sigmas, 0.0, 100.0);
  l.number("gate_odometry_scale_sigma", n.localizer.gate_odometry_scale_sigma, 0.0, 1.0);
  l.number("gate_odometry_noise_sigma_meters", n.localizer.gate_odometry_noise_sigma_meters,
           0.0, 10.0);
  l.number("gate_max_correction_meters_per_meter",
           n.localizer.gate_max_correction_meters_per_meter, 0.0, 100.0);
  l.number("gate_max_correction_step_meters", n.localizer.gate_max_correction_step_meters, 0.0,
           100.0);
  l.number("gate_evidence_window_meters", n.localizer.gate_evidence_window_meters, 0.0, 1000.0);
  l.number("gate_min_evidence_log_ratio", n.localizer.gate_min_evidence_log_ratio, 0.0, 1000.0);
  l.boolean("odometry_first", n.localizer.odometry_first);
  l.number("odometry_first_switch_meters", n.localizer.odometry_first_switch_meters, 0.0, 100.0);
  l.number("odometry_first_confirm_meters", n.localizer.odometry_first_confirm_meters, 0.0,
           1000.0);
  l.number("odometry_first_evidence_window_meters",
           n.localizer.odometry_first_evidence_window_meters, 0.0, 1000.0);
  l.number("odometry_first_min_log_ratio", n.localizer.odometry_first_min_log_ratio, -1000.0,
           1000.0);
  l.number("odometry_first_release_log_ratio", n.localizer.odometry_first_release_log_ratio,
           -1000.0, 1000.0);
  l.finish();
}

// "compass_check": the compass-sense check of a taught route.
void read_compass_check(StrictObject& o, nav::NavOptions& n) {
  auto k = o.child("compass_check");
  k.degrees_as_radians("min_turn_degrees", n.compass_check.min_turn_radians, 0.0, 1e6);
  k.number("step_meters", n.compass_check.step_meters, 0.01, 100.0);
  k.degrees_as_radians("min_step_turn_degrees", n.compass_check.min_step_turn_radians, 0.0, 180.0);
  k.degrees_as_radians("max_step_turn_degrees", n.compass_check.max_step_turn_radians, 0.0, 180.0);
  if (n.compass_check.min_step_turn_radians > n.compass_check.max_step_turn_radians) {
    k.fail("min_step_turn_degrees", "must not exceed max_step_turn_degrees (no step would count)");
  }
  k.number("min_azimuth_turn_per_heading_turn",
           n.compass_check.min_azimuth_turn_per_heading_turn, -10.0, 10.0);
  k.finish();
}

// "recovery": the extension method dcs_recovery.
void read_recovery(StrictObject& o, nav::NavOptions& n) {
  auto r = o.child("recovery");  // extension method dcs_recovery only (nav/options.h)
  auto& ro = n.recovery;
  r.number("sample_spacing_meters", ro.sample_spacing_meters, 0.01, 10.0);
  r.number("window_meters", ro.window_meters, 0.05, 100.0);
  if (ro.window_meters / ro.sample_spacing_meters > nav::RecoveryOptions::kMaxSamples) {
    r.fail("window_meters", "window_meters / sample_spacing_meters must not exceed " +
                                std::to_string(nav::RecoveryOptions::kMaxSamples) + " samples");
  }
  r.number("min_coverage_fraction", ro.min_coverage_fraction, 0.0, 1.0);
  r.number("max_spread_meters", ro.max_spread_meters, 0.0, 10.0);
  r.number("max_side_disagreement_meters", ro.max_side_disagreement_meters, 0.0, 10.0);
  r.boolean("allow_one_side", ro.allow_one_side);
  r.number("max_offset_meters", ro.max_offset_meters, 0.0, 20.0);
  r.number("max_drift_meters_per_meter", ro.max_drift_meters_per_meter, 0.0, 1.0);
  r.number("drift_margin_meters", ro.drift_margin_meters, 0.0, 20.0);
  r.finish();
}

// "compass_bias": the extension method dcs_recovery's compass bias (nav/compass_bias.h).
void read_compass_bias(StrictObject& o, nav::NavOptions& n) {
  auto b = o.child("compass_bias");  // extension method dcs_recovery only (nav/options.h)
  auto& bo = n.compass_bias;
  b.boolean("enabled", bo.enabled);
  b.number("sample_spacing_meters", bo.sample_spacing_meters, 0.01, 10.0);
  b.number("window_meters", bo.window_meters, 0.05, 500.0);
  if (bo.window_meters / bo.sample_spacing_meters > nav::CompassBiasOptions::kMaxSamples) {
    b.fail("window_meters", "window_meters / sample_spacing_meters must not exceed " +
                                std::to_string(nav::CompassBiasOptions::kMaxSamples) + " samples");
  }
  b.number("min_coverage_fraction", bo.min_coverage_fraction, 0.0, 1.0);
  b.number("max_fit_residual_meters", bo.max_fit_residual_meters, 0.0, 10.0);
  b.degrees_as_radians("max_bias_degrees", bo.max_bias_radians, 0.0, 45.0);
  b.number("fade_length_meters", bo.fade_length_meters, 0.0, 100000.0);
  b.boolean("apply_to_mnpc", bo.apply_to_mnpc);
  b.finish();
}

// "dynamic_returns": the extension method dcs_recovery's moving returns (nav/dynamic_returns.h).
void read_dynamic_returns(StrictObject& o, nav::NavOptions& n) {
  auto d = o.child("dynamic_returns");  // extension method dcs_recovery only (nav/options.h)
  auto& dr = n.dynamic_returns;
  d.boolean("enabled", dr.enabled);
  d.number("store_spacing_meters", dr.store_spacing_meters, 0.01, 10.0);
  d.number("reference_travel_meters", dr.reference_travel_meters, 0.0, 100.0);
  d.number("max_reference_travel_meters", dr.max_reference_travel_meters, 0.0, 100.0);
  d.integer("reference_count", dr.reference_count, 1, nav::DynamicReturnOptions::kMaxHeld);
  // The farthest reference, reference_count x reference_travel_meters back, must be findable.
  const double farthest = dr.reference_count * dr.reference_travel_meters;
  if (dr.reference_count > 1 && !(dr.reference_travel_meters > 0.0)) {
    d.fail("reference_count", "more than one reference needs reference_travel_meters above 0");
  } else if (dr.max_reference_travel_meters < farthest) {
    d.fail("max_reference_travel_meters",
           "must not be below reference_count x reference_travel_meters");
  } else if (dr.max_reference_travel_meters - farthest < dr.store_spacing_meters * 1.0001) {
    d.fail("max_reference_travel_meters",
           "must exceed reference_count x reference_travel_meters by more than "
           "store_spacing_meters (no held scan would fall between them)");
  } else if (dr.max_reference_travel_meters / dr.store_spacing_meters >=
             nav::DynamicReturnOptions::kMaxHeld) {
    d.fail("max_reference_travel_meters",
           "max_reference_travel_meters / store_spacing_meters must be below " +
               std::to_string(nav::DynamicReturnOptions::kMaxHeld) + " held scans");
  }
  d.number("see_through_margin_meters", dr.see_through_margin_meters, 0.0, 10.0);
  d.number("max_check_range_meters", dr.max_check_range_meters, 0.0, 100.0);
  d.finish();
}

}  // namespace

void read_nav_options(StrictObject o, nav::NavOptions& n) {
  read_lateral_window(o, n);
  read_obstacle(o, n);
  read_arbiter(o, n);
  read_control(o, n);
  read_localizer(o, n);
  read_compass_check(o, n);
  read_recovery(o, n);
  read_compass_bias(o, n);
  read_dynamic_returns(o, n);
  o.number("lidar_forward_offset_meters", n.lidar_forward_offset_meters, -5.0, 5.0);
  o.number("wheel_base_meters", n.wheel_base_meters, 0.01, 10.0);
  o.integer("expected_beam_count", n.expected_beam_count, 0, 100000);
  o.number("route_end_tolerance_meters", n.route_end_tolerance_meters, 0.0, 100.0);
  o.finish();
}

}  // namespace magnav::config
