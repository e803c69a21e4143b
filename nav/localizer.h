#pragma once
// method.md §4: d_t from odometry fixed by magnetic anomaly matching, theta_t from odometry
// corrected by the magnetic azimuth where the field is stable.
//
// Algorithm (see nav/README.md for the measurements behind it): a 1-D Bayes grid over the
// along-track distance d that moves with odometry (the grid origin shifts by the scaled
// odometric travel, so motion costs no interpolation), a diffusion that models what is left of
// the odometry scale error, and a robust bz likelihood against the map's bz profile, applied
// only after min_motion_for_update_meters of travel (never while stopped). The odometry scale
// is estimated online from confident fixes. No heap allocation after reset().
#include <cstdint>
#include <vector>

#include "nav/options.h"
#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::nav {


struct LocalizerEstimate {
  double d_m = 0.0;
  double d_sigma_m = 0.0;
  double theta_rad = 0.0;
  double confidence = 0.0;     // 0..1
  double odometry_d_m = 0.0;   // d from odometry alone (no magnetic correction)
  double pm = kNaN;            // 1 - |bz_n - bz_t| / bmax at the estimate, last update
  double odometry_scale = 1.0; // estimated d per odometric metre
  double bz_sigma_gauss = kNaN; // the bz sigma the likelihood uses now (adaptive, >= floor)
  double bz_bias_gauss = 0.0;   // estimated offset of today's bz against the map
  bool heading_corrected = false;     // last magnetometer sample corrected theta
  std::uint32_t magnetic_updates = 0; // grid updates applied since reset
  // The gate (options.h): what the grid says, and why d_m did or did not take it.
  double grid_d_m = 0.0;              // the magnetic grid's posterior mean
  double grid_sigma_m = 0.0;          // its std
  double peak_mass = kNaN;            // posterior mass within the mode +- peak half width
  double innovation_sigmas = kNaN;    // |grid_d - d (before)| / its allowed std
  double evidence_log_ratio = 0.0;    // the windowed evidence for the grid's track over d's
  LocalizerGate gate = LocalizerGate::kNoUpdate;  // the last update's decision
  std::uint32_t gate_rejections = 0;  // updates whose correction was not taken, since reset
  // Odometry first (options.h): whether the grid has been let in, and the travel over which it
  // has disagreed with odometry alone by the switch distance so far (0 once let in).
  bool odometry_first_locked = false;
  double odometry_first_run_m = 0.0;
  double odometry_first_log_ratio = 0.0;  // windowed evidence, grid's track over odometry's
};

class Localizer {
 public:
  explicit Localizer(const LocalizerOptions& options, double bmax_gauss = 1.0);
  // map must outlive the localizer or the next reset. Allocation happens here, not in updates.
  void reset(const RouteMap* map, double d0_m, double theta0_rad);
  // Odometric travel [m] (signed) and heading change [rad] since the last call.
  void predict(double delta_travel_m, double delta_heading_rad);
  // One magnetometer sample. Non-finite values are ignored.
  void update_magnetic(double bz_gauss, double theta_y_rad);
  const LocalizerEstimate& estimate() const { return estimate_; }
  const LocalizerOptions& options() const { return options_; }

  // The grid, for inspection and tests: cell i is at d = grid_origin_m() + i * resolution.
  const std::vector<double>& grid() const { return p_; }
  double grid_origin_m() const { return origin_m_; }

 private:
  double map_bz(double d_m) const;
  void diffuse();
  void recenter();
  void summarize();
  void set_sigma(double sigma_m);
  void record_fix(bool force);
  void gate(double travel_since_last_m, double bz_gauss, double bz_sigma_gauss);
  double gate_peak_mass();
  void update_gate_evidence(double travel_since_last_m, double bz_gauss, double bz_sigma_gauss);
  LocalizerGate gate_decision(double mass, double c, double allowed) const;
  bool odometry_first_step(LocalizerGate decision, double c, double travel_since_last_m, double grid_var);
  void correct_heading(double bz_gauss, double theta_y_rad);
  void weigh_bz(double bz, double bz_sigma);
  void adapt_bz_noise_and_bias(double bz, double bz_sigma);
  void set_output_sigma();

  LocalizerOptions options_;
  double bmax_gauss_;
  const RouteMap* map_ = nullptr;
  LocalizerEstimate estimate_;

  std::vector<double> p_;        // probability per cell, sums to 1
  std::vector<double> scratch_;  // same size as p_
  std::vector<double> kernel_;
  double resolution_m_ = 0.05;
  double origin_m_ = 0.0;        // d of cell 0
  double pending_variance_m2_ = 0.0;
  double diffusion_travel_m_ = 0.0;  // net travel not yet turned into diffusion
  double grid_variance_m2_ = 0.0;  // variance of the grid itself [m^2]
  double equivalent_travel_m_ = 0.0;  // (sigma of the last posterior) / odometry_scale_sigma
  double since_update_m_ = 0.0;
  double theta_rad_ = 0.0;
  double scale_ = 1.0;
  double residual_mean_abs_gauss_ = 0.0;  // running mean |bz_t - bias - bz_map(d_est)|
  double bias_gauss_ = 0.0;               // estimated bz_t - bz_map offset
  double scale_sigma_ = 0.0;  // residual relative std of scale_ (prior until the fit is usable)
  // Weighted line fit d = a + scale * odo over fixes, x and y relative to the newest fix.
  double fit_w_ = 0.0, fit_x_ = 0.0, fit_y_ = 0.0, fit_xx_ = 0.0, fit_xy_ = 0.0;
  bool have_fix_ = false;
  double last_fix_odo_m_ = 0.0, last_fix_d_m_ = 0.0;
  // The gated output: d_m dead-reckoned from the last accepted fix.
  double grid_d_m_ = 0.0;            // the grid's posterior mean
  double out_anchor_var_m2_ = 0.0;   // variance of d_m at the last accepted fix
  double out_travel_m_ = 0.0;        // |travel| since the last accepted fix
  double gate_travel_m_ = 0.0;       // |travel| since the last gate decision
  double evidence_log_ratio_ = 0.0;  // windowed log L(grid track) - log L(dead reckoning)
  bool odometry_first_locked_ = true;  // false: d is odometry alone (options.h)
  double odometry_first_run_m_ = 0.0;  // travel with |grid - d| >= the switch distance in a row
  double odometry_first_log_ratio_ = 0.0;  // windowed log L(grid track) - log L(odometry alone)
  double odometry_travel_m_ = 0.0;          // |odometric travel| since reset
};

}  // namespace magnav::nav
