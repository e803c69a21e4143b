#pragma once
// Every parameter the paper fixes or the project decided, with its unit in its name.
// Defaults here equal config/magnav.json; the server loads that file strictly into these structs.
#include <cmath>

namespace magnav::nav {

inline constexpr double kDegToRad = M_PI / 180.0;

// method.md §3: the frame in which the windows are laid and |y| is measured. kRobot: the robot's
// own (the paper's words); kRoute: the scan turned by the heading error (robot heading - the map
// node's heading) so that g_t is measured in the frame g_n was recorded in; kNode: turned as in
// kRoute and laid d_t - d_n back along the path, at the node's along-track position, where g_n
// was recorded (nav/README.md).
enum class LateralFrame { kRobot, kRoute, kNode };
inline constexpr int kLateralFrameCount = 3;

// method.md §3: two scan windows, front-left and front-right.
struct LateralWindowOptions {
  double range_meters = 6.0;                // R
  double angle_radians = 30.0 * kDegToRad;  // alpha; left window [90-alpha, 90] deg, right mirrored
  LateralFrame frame = LateralFrame::kNode;
  // Front-edge correction (an addition to the paper, nav/README.md "The front edge"): when a
  // window's minimum |y| is clipped by its front edge (the surface keeps getting nearer across the
  // 90-alpha ray), g follows where that ray meets the surface, not a lateral distance, and g_n - g_t
  // moves by k times the lateral offset, k = sin(b) cos(phi) / sin(b - phi) for an edge at bearing
  // b and a surface at angle phi to the path (0 for a wall square across the path, 1 along it).
  // With the correction on, the side's offset is (g_n - g_t) / k, k fitted to the returns within
  // front_edge_fit_meters of the minimum (k = 1 when fewer than 3 returns are there); k <
  // front_edge_min_gain makes the side carry no offset that scan (the surface is nearly square
  // across the path, or leans away beyond the edge: k < 0). A clipped minimum has k < 1 (it
  // under-reads the offset); a fit above 1 (noise on a wall along the path) is taken as 1. Off:
  // the paper's g_n - g_t (k = 1) always.
  bool front_edge_correction = true;
  double front_edge_fit_meters = 0.3;
  double front_edge_min_gain = 0.5;
};

// A box ahead of the robot; any valid return inside it is an obstacle (stop, never swerve).
struct ObstacleOptions {
  double box_length_meters = 1.0;  // from the LIDAR origin forward
  double box_width_meters = 0.8;   // total width, centred on the robot's x axis
  double min_range_meters = 0.1;   // returns nearer than this are ignored (the robot's own body)
  int min_points = 2;              // returns needed inside the box to call it an obstacle
  double clear_time_seconds = 0.5; // the box must be empty this long before moving again
};

// method.md §6 (paper eqs. 5-6).
struct ArbiterOptions {
  double lidar_difference_threshold_meters = 1.0;
  double bmax_gauss = 1.0;
  double pm_threshold = 0.998;
  // alpha_i, positive fixed numbers; only their order matters in the paper's rule.
  double alpha_mnpc = 4.0;
  double alpha_magnetic = 3.0;
  double alpha_geometric = 2.0;
  double alpha_odometry = 1.0;
  // A sensor older than its timeout makes its navigators ineligible.
  double magnetometer_timeout_seconds = 0.25;
  double lidar_timeout_seconds = 0.2;
  double odometry_timeout_seconds = 0.1;
  // A window present on one side of the comparison (map or scan) and absent on the other.
  // false (method.md §6 Decision): counts as a difference larger than the threshold. true: absent
  // means nothing within the window radius R, so the other side's true value is at least
  // R cos(alpha); the difference is then at least R cos(alpha) - present, and is judged by that
  // bound (unreliable only when the bound exceeds the threshold; the side carries no offset).
  bool absent_window_is_beyond_range = false;
  // Extension method `dcs_hysteresis` only: a lower-priority winner must have been the best
  // eligible one for this long before it takes over from a higher one that dropped out... and
  // a higher one must be eligible this long before it takes back control.
  double hysteresis_dwell_seconds = 0.5;
};

// The control law shared by every navigator (method.md §5 Decision).
struct ControlOptions {
  double speed_mps = 0.6;                    // constant forward speed during repeat
  double heading_gain_per_second = 1.5;      // omega = k_theta * heading error ...
  double lateral_gain_rad_per_meter = 0.6;   // ... with lateral offset turned into a heading
  double max_lateral_correction_rad = 0.5;   //     correction, clamped to this
  double max_omega_radps = 0.8;
  double max_omega_rate_radps2 = 4.0;        // slew limit on omega
  // Feed-forward of the taught path's curvature (from the map's theta_n), shared by every
  // navigator: omega += gain * speed * curvature at d_t + preview, the curvature being the
  // heading change between the nodes at +-half_window over their distance. Without it the
  // heading loop lags through corners (nav/README.md has the figures). 0 = pure feedback.
  double curvature_feedforward_gain = 1.0;
  double curvature_preview_meters = 0.2;
  double curvature_half_window_meters = 0.3;
  // Integral action on the lateral offset (geometric and MNPC navigators): each keeps the
  // integral over travel distance of the lateral offset it measured while eligible, and adds
  // -gain * integral (clamped to max_lateral_integral_correction_rad) to its heading correction.
  // It removes the steady offset a biased heading reference (compass repeatability, odometric
  // heading) leaves under proportional control, and keeps compensating that bias where the
  // windows see nothing (a landmark-less area). 0 = proportional only.
  double lateral_integral_gain_rad_per_square_meter = 0.03;
  double max_lateral_integral_correction_rad = 0.05;
};

// Extension method `dcs_recovery` only (nav/README.md "Recovery"): a robot more than the
// paper's threshold off the path re-acquires its lateral offset from the scan. Every scan the
// core records, every sample_spacing_meters of odometric travel, each side's offset against the
// map (left: (gl_n - gl_t) / gain, right: (gr_t - gr_n) / gain) less the robot's own dead-reckoned
// sideways motion relative to the path since the start (the integral of sin(theta_t - theta_n)
// over travel). Where the paper's LIDAR rule fails, the samples of the last window_meters are a
// hypothesis test for "the whole scan is the map seen from one lateral offset": a side is
// consistent when at least min_coverage_fraction of the window's samples have an offset and none
// is farther than max_spread_meters from their median; both consistent sides must agree within
// max_side_disagreement_meters (allow_one_side: one consistent side is enough when the other has
// too few samples to judge, and its median, from at least 3, agrees). The offset (the mean of the
// consistent sides' medians plus the robot's sideways motion since) must be at most
// max_offset_meters and reachable by drift since the last scan the paper's rule accepted: within
// drift_margin_meters + max_drift_meters_per_meter * travel of that scan's offset moved by the
// robot's dead-reckoned sideways motion since. Then the geometric and MNPC navigators are
// eligible (their other sensors permitting) and steer by that offset.
struct RecoveryOptions {
  static constexpr int kMaxSamples = 128;  // window_meters / sample_spacing_meters at most this
  double sample_spacing_meters = 0.2;
  double window_meters = 3.0;
  double min_coverage_fraction = 0.6;
  double max_spread_meters = 0.15;
  double max_side_disagreement_meters = 0.3;
  bool allow_one_side = true;
  double max_offset_meters = 2.5;
  double max_drift_meters_per_meter = 0.05;
  double drift_margin_meters = 0.3;
};

// Extension method `dcs_recovery` only (nav/README.md "Compass bias"): the day's compass bias,
// learned where the paper's LIDAR rule holds the robot on the path. Every sample_spacing_meters of
// odometric travel the core records the compass's innovation theta_y,t - theta_y,n (when the
// magnetometer is fresh and reliable) and the accepted lateral offset (when the paper's LIDAR rule
// accepts the scan). When at least min_coverage_fraction of the last window_meters holds both,
// the bias is the mean innovation less the robot's mean heading against the path (the slope of
// the offset's straight-line fit over travel), taken when the fit's RMS residual is at most
// max_fit_residual_meters (the windows saw one steady geometry) and it is at most
// max_bias_radians; it is held until the next such window, fading over fade_length_meters. The
// magnetic navigator (and MNPC when apply_to_mnpc) steer by theta_y,t - bias.
struct CompassBiasOptions {
  static constexpr int kMaxSamples = 256;  // window_meters / sample_spacing_meters at most this
  bool enabled = true;
  double sample_spacing_meters = 0.2;
  double window_meters = 20.0;
  double min_coverage_fraction = 0.95;
  double max_fit_residual_meters = 0.1;
  double max_bias_radians = 5.0 * 3.14159265358979323846 / 180.0;
  // The learned bias fades as exp(-travel since it was learned / fade_length_meters); 0 holds it
  // unfaded until the next accepted window.
  double fade_length_meters = 100.0;
  bool apply_to_mnpc = false;
};

// Extension method `dcs_recovery` only (nav/README.md "Moving returns", nav/dynamic_returns.h):
// a scan is held every store_spacing_meters of odometric travel (at most kMaxHeld); each new
// scan is compared with the newest held one at least reference_travel_meters back (and at most
// max_reference_travel_meters: none, nothing is taken out), and with reference_count k > 1 also
// with the newest held at least 2, ..., k times reference_travel_meters back (within the maximum).
// A return within max_check_range_meters moved in when one reference's beams at its place (the
// nearest and both neighbours) all ended more than see_through_margin_meters beyond it; it is
// then left out of the lateral windows (the obstacle box still sees every return).
struct DynamicReturnOptions {
  static constexpr int kMaxHeld = 16;
  bool enabled = true;
  double store_spacing_meters = 0.25;
  double reference_travel_meters = 1.0;
  double max_reference_travel_meters = 3.5;
  int reference_count = 3;
  double see_through_margin_meters = 0.3;
  double max_check_range_meters = 8.0;
};

struct LocalizerOptions {
  // 1-D Bayes grid over along-track distance d, odometry motion model, robust bz likelihood.
  double grid_resolution_meters = 0.05;
  double window_half_width_meters = 5.0;     // grid spans d_est +- this (recentred as it moves)
  double initial_sigma_meters = 0.1;         // std of d at reset()
  // Motion model. The odometry scale is estimated online (below); what is left of the scale
  // error grows the along-track variance like (odometry_scale_sigma * travel)^2 since the last
  // narrow posterior, plus a random walk of odometry_noise_sigma_meters after each metre of
  // travel (variance odometry_noise_sigma_meters^2 per metre, independent of the call rate).
  double odometry_scale_sigma = 0.03;        // before the online scale fit is usable
  double odometry_scale_sigma_floor = 0.003; // never assume the fitted scale better than this
  double odometry_noise_sigma_meters = 0.01;
  // Likelihood: (1 - p_out) * exp(-z^2 / 2) + p_out, z = (bz_t - bz_map(d)) / bz_sigma.
  double bz_sigma_gauss = 0.003;             // measurement + map noise of bz: the floor
  // The sigma actually used is max(bz_sigma_gauss, 1.25 * running mean |bz_t - bz_map(d_est)|):
  // the residual at the estimate, each sample clipped to 3 sigma, averaged with this weight per
  // update (a plain mean over the first 1/rate updates). It rises on noisy sensors (hand-held,
  // tilted) and in disturbed fields, which makes the matching more cautious there, and falls
  // back to the floor where the field is clean. 0 disables it (sigma = bz_sigma_gauss).
  double bz_noise_adaptation_rate = 0.02;
  // A constant offset between the teach day's and today's bz (sensor offset, tilt, temperature)
  // shifts every match by offset / gradient. It is estimated as the running mean of the signed
  // residual (clipped to 3 sigma) with this weight per update, limited to +- bz_bias_max_gauss,
  // and subtracted before matching. 0 disables it.
  double bz_bias_adaptation_rate = 0.02;
  double bz_bias_max_gauss = 0.02;
  double bz_outlier_probability = 0.2;       // robust mixture weight: one sample can never
                                             // change the odds of two cells by more than 1/p_out
  double min_motion_for_update_meters = 0.1; // magnetic update after this much travel (about
                                             // one map node: map noise is independent per
                                             // node); none while (nearly) stopped
  // Online odometry scale (d per odometric metre) from confident fixes: weighted line fit of d
  // against odometric travel with exponential forgetting.
  double fix_sigma_meters = 0.1;             // a posterior this narrow is a fix
  double fix_min_spacing_meters = 1.0;       // odometric travel between two fixes
  double scale_memory_meters = 200.0;        // forgetting length of the fit
  double scale_min_baseline_meters = 5.0;    // weighted spread of fixes needed to use the fit
  double max_scale_correction = 0.15;        // |scale - 1| is clamped to this
  // Heading: theta from odometry, pulled toward theta_n + (theta_y,t - theta_y,n) where the field
  // is stable: pm >= stable_field_pm_threshold and the map azimuth varies by at most
  // stable_azimuth_variation_radians over +- 0.5 m around the node.
  double heading_correction_gain = 0.05;     // per magnetometer sample, 0..1
  double stable_field_pm_threshold = 0.998;
  double stable_azimuth_variation_radians = 3.0 * kDegToRad;
  double confidence_sigma_meters = 0.25;     // confidence = exp(-d_sigma / this)
  // The gate (nav/README.md, "Knowing when it does not know"): the reported d is dead reckoning
  // (odometry x the fitted scale) from the last accepted fix; a magnetic update moves it to the
  // grid's posterior mean only when the posterior is narrow, single-peaked and consistent with
  // what the odometry can have drifted since the last accepted fix. Otherwise it holds (dead
  // reckoning) and says why. gate_enabled false (the default: on the lap set the gate did not
  // beat the grid, docs/experiments.md) = the grid's mean is reported as it is, and the
  // telemetry still says what the gate would have decided (peak mass, innovation, decision).
  bool gate_enabled = false;
  double gate_max_sigma_meters = 0.3;              // posterior std above this: too wide
  double gate_peak_half_width_meters = 0.25;       // the peak: the mode +- this
  double gate_min_peak_mass_fraction = 0.7;        // mass in the peak below this: ambiguous
  // Innovation |d_grid - d_out| must be within gate_max_innovation_sigmas x sqrt(grid variance
  // + the dead reckoning's variance); the latter grows like (gate_odometry_scale_sigma x L)^2
  // + (gate_odometry_noise_sigma_meters)^2 L over the travel L since the last accepted fix.
  double gate_max_innovation_sigmas = 3.0;
  double gate_odometry_scale_sigma = 0.05;
  double gate_odometry_noise_sigma_meters = 0.05;  // per sqrt(metre)
  // An accepted correction moves d by at most this per metre of travel since the last gate
  // decision, plus gate_max_correction_step_meters per update (a bounded correction rate).
  double gate_max_correction_meters_per_meter = 1.0;
  double gate_max_correction_step_meters = 0.05;
  // Evidence over a window (a sequential likelihood-ratio test): the bz log-likelihood of the
  // grid's track minus that of the dead-reckoned d, summed over the updates with exponential
  // forgetting over gate_evidence_window_meters of travel. d takes the grid only while the sum
  // is >= gate_min_evidence_log_ratio: a correction the field does not explain better than the
  // odometry does is not taken. 0 = no such test.
  double gate_evidence_window_meters = 3.0;
  double gate_min_evidence_log_ratio = 0.0;
  // Odometry first (nav/README.md, "Odometry first"; chosen on the lap set's tuning half): the
  // reported d is odometry alone (d0 + the raw odometric travel, no fitted scale) until the
  // grid has disagreed with it by at least odometry_first_switch_meters, with a posterior the
  // gate would not call too wide or ambiguous and a windowed evidence for the grid's track over
  // odometry alone's of at least odometry_first_min_log_ratio, over
  // odometry_first_confirm_meters of travel in a row; from then on d is the grid's (through the
  // gate above when gate_enabled), until that evidence falls below
  // odometry_first_release_log_ratio: then d is odometry alone again. The evidence is the sum,
  // over updates, of log L(bz | grid's d) - log L(bz | odometry alone's d) (the robust mixture),
  // forgetting over odometry_first_evidence_window_meters of travel. false = the grid (or the
  // gate) from the first update.
  bool odometry_first = true;
  double odometry_first_switch_meters = 0.2;
  double odometry_first_confirm_meters = 0.5;
  double odometry_first_evidence_window_meters = 3.0;
  double odometry_first_min_log_ratio = 0.0;
  double odometry_first_release_log_ratio = -2.0;
};


// nav/compass_check.h: the taught map's azimuth must turn with its odometric heading.
struct CompassCheckOptions {
  double min_turn_radians = 90.0 * kDegToRad;  // the route must turn this much to be judged
  double step_meters = 1.0;                    // heading / azimuth differences over this travel
  // Only steps that turn at least this much count as turns (odometric drift and encoder jitter
  // do not, and the compass is not expected to follow them) ...
  double min_step_turn_radians = 3.0 * kDegToRad;
  // ... and at most this much: a turn near 180 deg within one step (a U-turn on the spot) has no
  // sense after wrapping, so it is left out.
  double max_step_turn_radians = 120.0 * kDegToRad;
  double min_azimuth_turn_per_heading_turn = 0.5;  // slope below this: refused
};

struct NavOptions {
  LateralWindowOptions lateral;
  ObstacleOptions obstacle;
  ArbiterOptions arbiter;
  ControlOptions control;
  LocalizerOptions localizer;
  CompassCheckOptions compass_check;
  RecoveryOptions recovery;
  CompassBiasOptions compass_bias;
  DynamicReturnOptions dynamic_returns;
  double lidar_forward_offset_meters = 0.0;  // LIDAR origin ahead of the axle centre
  double wheel_base_meters = 0.5;            // nominal, for odometry from wheel increments
  int expected_beam_count = 1081;            // 0 = accept any count
  double route_end_tolerance_meters = 0.2;   // repeat is done within this of the route end
};

}  // namespace magnav::nav
