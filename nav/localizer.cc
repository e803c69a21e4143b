#include "nav/localizer.h"

#include <algorithm>
#include <cmath>

#include "nav/angle_math.h"

namespace magnav::nav {

Localizer::Localizer(const LocalizerOptions& options, double bmax_gauss)
    : options_(options), bmax_gauss_(bmax_gauss) {}

void Localizer::reset(const RouteMap* map, double d0_m, double theta0_rad) {
  map_ = map;
  resolution_m_ = options_.grid_resolution_meters > 0.0 ? options_.grid_resolution_meters : 0.05;
  const int half = std::max(1, static_cast<int>(std::ceil(options_.window_half_width_meters /
                                                          resolution_m_)));
  const std::size_t n = static_cast<std::size_t>(2 * half + 1);
  p_.assign(n, 0.0);
  scratch_.assign(n, 0.0);
  kernel_.assign(2 * n + 1, 0.0);
  origin_m_ = d0_m - static_cast<double>(half) * resolution_m_;
  const double sigma = std::max(options_.initial_sigma_meters, 0.5 * resolution_m_);
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = (origin_m_ + static_cast<double>(i) * resolution_m_ - d0_m) / sigma;
    p_[i] = std::exp(-0.5 * z * z);
    sum += p_[i];
  }
  for (double& v : p_) v /= sum;
  pending_variance_m2_ = 0.0;
  scale_sigma_ = options_.odometry_scale_sigma;
  residual_mean_abs_gauss_ = options_.bz_sigma_gauss / 1.25;
  bias_gauss_ = 0.0;
  equivalent_travel_m_ = scale_sigma_ > 0.0 ? sigma / scale_sigma_ : 0.0;
  since_update_m_ = 0.0;
  theta_rad_ = theta0_rad;
  scale_ = 1.0;
  fit_w_ = fit_x_ = fit_y_ = fit_xx_ = fit_xy_ = 0.0;
  have_fix_ = false;
  last_fix_odo_m_ = last_fix_d_m_ = 0.0;
  estimate_ = LocalizerEstimate{};
  grid_d_m_ = d0_m;
  out_anchor_var_m2_ = sigma * sigma;
  out_travel_m_ = 0.0;
  gate_travel_m_ = 0.0;
  odometry_first_locked_ = !options_.odometry_first;
  odometry_first_run_m_ = 0.0;
  odometry_first_log_ratio_ = 0.0;
  odometry_travel_m_ = 0.0;
  estimate_.odometry_first_locked = odometry_first_locked_;
  estimate_.d_m = d0_m;
  estimate_.odometry_d_m = d0_m;
  estimate_.theta_rad = theta0_rad;
  summarize();
  // A start known to within fix_sigma_meters is the first fix of the scale fit: the first
  // anomaly then already gives a baseline.
  if (options_.initial_sigma_meters <= options_.fix_sigma_meters) record_fix(true);
}

double Localizer::map_bz(double d_m) const {
  const std::vector<RouteNode>& nodes = map_->nodes();
  const double last = static_cast<double>(nodes.size() - 1);
  double f = d_m / map_->spacing_m();
  if (!(f > 0.0)) return nodes.front().bz_gauss;
  if (f >= last) return nodes.back().bz_gauss;
  const std::size_t i = static_cast<std::size_t>(f);
  f -= static_cast<double>(i);
  return nodes[i].bz_gauss + f * (nodes[i + 1].bz_gauss - nodes[i].bz_gauss);
}

void Localizer::predict(double delta_travel_m, double delta_heading_rad) {
  if (!std::isfinite(delta_travel_m) || !std::isfinite(delta_heading_rad) || p_.empty()) return;
  const double dd = scale_ * delta_travel_m;
  origin_m_ += dd;
  grid_d_m_ += dd;
  // Before odometry first lets the grid in, d is odometry alone: the raw travel, no fitted scale.
  estimate_.d_m += odometry_first_locked_ ? dd : delta_travel_m;
  estimate_.grid_d_m = grid_d_m_;
  out_travel_m_ += std::abs(dd);
  gate_travel_m_ += std::abs(dd);
  estimate_.odometry_d_m += delta_travel_m;
  odometry_travel_m_ += std::abs(delta_travel_m);
  theta_rad_ += delta_heading_rad;
  estimate_.theta_rad = theta_rad_;
  // Net (signed) travel: encoder jitter while standing still cancels out instead of adding up.
  since_update_m_ += delta_travel_m;
  // Diffusion from the net travel, folded in every half cell: encoder jitter while standing
  // still (+-1 tick) cancels out instead of widening the grid.
  diffusion_travel_m_ += dd;
  if (std::abs(diffusion_travel_m_) >= 0.5 * resolution_m_) {
    // d/dL of (sigma_s * L)^2 with L the equivalent travel since the last narrow posterior.
    const double ss = scale_sigma_;
    const double a = std::abs(diffusion_travel_m_);
    diffusion_travel_m_ = 0.0;
    pending_variance_m2_ += ss * ss * (2.0 * equivalent_travel_m_ * a + a * a) +
                            options_.odometry_noise_sigma_meters *
                                options_.odometry_noise_sigma_meters * a;
    equivalent_travel_m_ += a;
  }
  // Keep the reported sigma honest between updates; fold the diffusion into the grid once it
  // is worth a cell.
  if (pending_variance_m2_ >= resolution_m_ * resolution_m_) {
    diffuse();
    summarize();
  } else {
    set_sigma(std::sqrt(grid_variance_m2_ + pending_variance_m2_));
  }
}

void Localizer::set_sigma(double sigma_m) {
  estimate_.grid_sigma_m = sigma_m;
  if (!options_.gate_enabled && odometry_first_locked_) {
    estimate_.d_sigma_m = sigma_m;
  } else {
    set_output_sigma();
    return;
  }
  estimate_.confidence = options_.confidence_sigma_meters > 0.0
                             ? std::exp(-estimate_.d_sigma_m / options_.confidence_sigma_meters)
                             : 0.0;
}

// The dead reckoning's std since the last accepted fix, with the filter's own motion model.
void Localizer::set_output_sigma() {
  const double l = out_travel_m_;
  const double sn = options_.odometry_noise_sigma_meters;
  // Odometry alone (before odometry first lets the grid in) has the prior scale error.
  const double ss = odometry_first_locked_ ? scale_sigma_ : options_.odometry_scale_sigma;
  estimate_.d_sigma_m = std::sqrt(out_anchor_var_m2_ + ss * ss * l * l + sn * sn * l);
  estimate_.confidence = options_.confidence_sigma_meters > 0.0
                             ? std::exp(-estimate_.d_sigma_m / options_.confidence_sigma_meters)
                             : 0.0;
}

// Convolves the grid with a zero-mean kernel of variance pending_variance_m2_ (exact three-tap
// kernel below half a cell squared, a sampled Gaussian above).
void Localizer::diffuse() {
  const double var_cells = pending_variance_m2_ / (resolution_m_ * resolution_m_);
  pending_variance_m2_ = 0.0;
  if (!(var_cells > 0.0)) return;
  const long n = static_cast<long>(p_.size());
  long half = 1;
  if (var_cells <= 0.5) {
    kernel_[0] = 0.5 * var_cells;
    kernel_[1] = 1.0 - var_cells;
    kernel_[2] = 0.5 * var_cells;
  } else {
    const double sigma = std::sqrt(var_cells);
    half = std::min(n - 1, static_cast<long>(std::ceil(4.0 * sigma)));
    double sum = 0.0;
    for (long k = -half; k <= half; ++k) {
      const double v = std::exp(-0.5 * static_cast<double>(k * k) / var_cells);
      kernel_[static_cast<std::size_t>(k + half)] = v;
      sum += v;
    }
    for (long k = 0; k <= 2 * half; ++k) kernel_[static_cast<std::size_t>(k)] /= sum;
  }
  for (long i = 0; i < n; ++i) {
    double acc = 0.0;
    const long lo = std::max(-half, -i), hi = std::min(half, n - 1 - i);
    for (long k = lo; k <= hi; ++k) {
      acc += kernel_[static_cast<std::size_t>(k + half)] * p_[static_cast<std::size_t>(i + k)];
    }
    scratch_[static_cast<std::size_t>(i)] = acc;
  }
  double sum = 0.0;
  for (long i = 0; i < n; ++i) sum += scratch_[static_cast<std::size_t>(i)];
  if (sum > 0.0 && std::isfinite(sum)) {
    for (long i = 0; i < n; ++i) p_[static_cast<std::size_t>(i)] = scratch_[static_cast<std::size_t>(i)] / sum;
  }
}

// Heading: only where the field is stable (bz matches the map, the map azimuth is smooth).
void Localizer::correct_heading(double bz_gauss, double theta_y_rad) {
  const std::vector<RouteNode>& nodes = map_->nodes();
  const std::size_t ni = map_->nearest_index(estimate_.d_m);
  const RouteNode& node = nodes[ni];
  estimate_.pm = 1.0 - std::abs(node.bz_gauss - bz_gauss) / bmax_gauss_;
  const long reach = std::max(1L, std::lround(0.5 / map_->spacing_m()));
  double variation = 0.0;
  for (long k = -reach; k <= reach; ++k) {
    const long j = static_cast<long>(ni) + k;
    if (j < 0 || j >= static_cast<long>(nodes.size())) continue;
    variation = std::max(variation,
                         std::abs(wrap_pi(nodes[static_cast<std::size_t>(j)].theta_y_rad -
                                             node.theta_y_rad)));
  }
  estimate_.heading_corrected = false;
  if (estimate_.pm >= options_.stable_field_pm_threshold &&
      variation <= options_.stable_azimuth_variation_radians) {
    const double theta_mag = node.theta_rad + wrap_pi(theta_y_rad - node.theta_y_rad);
    theta_rad_ += options_.heading_correction_gain * wrap_pi(theta_mag - theta_rad_);
    estimate_.theta_rad = theta_rad_;
    estimate_.heading_corrected = true;
  }
}

// The grid's posterior times the robust likelihood of bz (bias removed) at each cell,
// normalised (restarted around the estimate if numerically dead).
void Localizer::weigh_bz(double bz, double bz_sigma) {
  const double inv_sigma = 1.0 / bz_sigma;
  const double p_out = options_.bz_outlier_probability;
  double sum = 0.0;
  const std::size_t n = p_.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double z =
        (bz - map_bz(origin_m_ + static_cast<double>(i) * resolution_m_)) * inv_sigma;
    p_[i] *= (1.0 - p_out) * std::exp(-0.5 * z * z) + p_out;
    sum += p_[i];
  }
  if (!(sum > 1e-300) || !std::isfinite(sum)) {
    // Numerically dead (cannot happen with p_out > 0): restart around the estimate.
    const double sigma = std::max(estimate_.d_sigma_m, options_.initial_sigma_meters);
    sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double z = (origin_m_ + static_cast<double>(i) * resolution_m_ - estimate_.d_m) / sigma;
      p_[i] = std::exp(-0.5 * z * z);
      sum += p_[i];
    }
  }
  for (double& v : p_) v /= sum;
}

// The residual at the grid's estimate feeds the bz noise and the bz bias estimates.
void Localizer::adapt_bz_noise_and_bias(double bz, double bz_sigma) {
  const double signed_residual =
      std::clamp(bz - map_bz(grid_d_m_), -3.0 * bz_sigma, 3.0 * bz_sigma);
  // Plain running means over the first 1/rate updates, then exponential forgetting.
  const double first = 1.0 / static_cast<double>(estimate_.magnetic_updates + 1);
  if (options_.bz_noise_adaptation_rate > 0.0) {
    const double rate = std::max(options_.bz_noise_adaptation_rate, first);
    residual_mean_abs_gauss_ += rate * (std::abs(signed_residual) - residual_mean_abs_gauss_);
  }
  if (options_.bz_bias_adaptation_rate > 0.0) {
    const double bias_rate = std::max(options_.bz_bias_adaptation_rate, first);
    bias_gauss_ = std::clamp(bias_gauss_ + bias_rate * signed_residual,
                             -options_.bz_bias_max_gauss, options_.bz_bias_max_gauss);
    estimate_.bz_bias_gauss = bias_gauss_;
  }
}

void Localizer::update_magnetic(double bz_gauss, double theta_y_rad) {
  if (map_ == nullptr || map_->size() < 2 || p_.empty()) return;
  if (!std::isfinite(bz_gauss) || !std::isfinite(theta_y_rad)) return;
  correct_heading(bz_gauss, theta_y_rad);

  // Along-track: no update while (nearly) stopped.
  if (std::abs(since_update_m_) < options_.min_motion_for_update_meters) return;
  since_update_m_ = 0.0;
  diffuse();
  const double bz = bz_gauss - bias_gauss_;
  const double bz_sigma = std::max(options_.bz_sigma_gauss, 1.25 * residual_mean_abs_gauss_);
  estimate_.bz_sigma_gauss = bz_sigma;
  weigh_bz(bz, bz_sigma);
  ++estimate_.magnetic_updates;
  summarize();
  adapt_bz_noise_and_bias(bz, bz_sigma);
  recenter();
  if (scale_sigma_ > 0.0) equivalent_travel_m_ = estimate_.grid_sigma_m / scale_sigma_;
  gate(gate_travel_m_, bz, bz_sigma);
  // Every confident grid fix feeds the scale fit, as without the gate: feeding only the fixes
  // the gate took starves the fit on laps with a large scale error (docs/experiments.md).
  record_fix(false);
}

// Decides whether the reported d takes the grid's estimate (options.h, nav/README.md).
// The posterior mass within the gate's half width of the grid's mode (estimate_.peak_mass).
double Localizer::gate_peak_mass() {
  const std::size_t n = p_.size();
  std::size_t mode = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (p_[i] > p_[mode]) mode = i;
  }
  const long h = std::lround(options_.gate_peak_half_width_meters / resolution_m_);
  const long lo = std::max(0L, static_cast<long>(mode) - h);
  const long hi = std::min(static_cast<long>(n) - 1, static_cast<long>(mode) + h);
  double mass = 0.0;
  for (long i = lo; i <= hi; ++i) mass += p_[static_cast<std::size_t>(i)];
  estimate_.peak_mass = mass;
  return mass;
}

// Windowed evidence for the grid's d over the current d and over odometry alone's.
void Localizer::update_gate_evidence(double travel_since_last_m, double bz_gauss, double bz_sigma_gauss) {
  // Windowed evidence: robust log-likelihood of this bz at the grid's d and at the current d.
  const double p_out = options_.bz_outlier_probability;
  auto loglik = [&](double d) {
    const double z = (bz_gauss - map_bz(d)) / bz_sigma_gauss;
    return std::log((1.0 - p_out) * std::exp(-0.5 * z * z) + p_out);
  };
  const double w = options_.gate_evidence_window_meters;
  const double forget = w > 0.0 ? std::exp(-travel_since_last_m / w) : 0.0;
  evidence_log_ratio_ = forget * evidence_log_ratio_ + loglik(grid_d_m_) - loglik(estimate_.d_m);
  estimate_.evidence_log_ratio = evidence_log_ratio_;
  // Odometry first: the same, for the grid's track against odometry alone's.
  const double wo = options_.odometry_first_evidence_window_meters;
  const double forget_o = wo > 0.0 ? std::exp(-travel_since_last_m / wo) : 0.0;
  odometry_first_log_ratio_ = forget_o * odometry_first_log_ratio_ + loglik(grid_d_m_) -
                              loglik(estimate_.odometry_d_m);
  estimate_.odometry_first_log_ratio = odometry_first_log_ratio_;
}

// What the gate decides for the grid's fix: the first test it fails, else accepted (before the
// rate limit).
LocalizerGate Localizer::gate_decision(double mass, double c, double allowed) const {
  if (!(estimate_.grid_sigma_m <= options_.gate_max_sigma_meters)) {
    return LocalizerGate::kTooWide;
  } else if (!(mass >= options_.gate_min_peak_mass_fraction)) {
    return LocalizerGate::kAmbiguous;
  } else if (!(std::abs(c) <= options_.gate_max_innovation_sigmas * allowed)) {
    return LocalizerGate::kInconsistent;
  } else if (options_.gate_min_evidence_log_ratio > 0.0 &&
             !(evidence_log_ratio_ >= options_.gate_min_evidence_log_ratio)) {
    return LocalizerGate::kUnexplained;
  }
  return LocalizerGate::kAccepted;
}

// Odometry first: the release back to odometry alone, and while not locked the count towards
// the switch; true when the gate is done for this fix (d stays odometry's, or the switch took it).
bool Localizer::odometry_first_step(LocalizerGate decision, double c, double travel_since_last_m,
                                    double grid_var) {
  if (options_.odometry_first && odometry_first_locked_ &&
      odometry_first_log_ratio_ < options_.odometry_first_release_log_ratio) {
    // The field no longer favours the grid's track over odometry alone's: back to odometry.
    odometry_first_locked_ = false;
    estimate_.odometry_first_locked = false;
    odometry_first_run_m_ = 0.0;
    estimate_.d_m = estimate_.odometry_d_m;
    out_anchor_var_m2_ = options_.initial_sigma_meters * options_.initial_sigma_meters;
    out_travel_m_ = odometry_travel_m_;
  }
  if (!odometry_first_locked_) {
    // Odometry first: d stays odometry alone until the grid has disagreed with it by at least
    // the switch distance, with a confident posterior, over the confirm travel in a row.
    const bool confident =
        decision != LocalizerGate::kTooWide && decision != LocalizerGate::kAmbiguous;
    if (confident && std::abs(c) >= options_.odometry_first_switch_meters &&
        odometry_first_log_ratio_ >= options_.odometry_first_min_log_ratio) {
      odometry_first_run_m_ += travel_since_last_m;
    } else {
      odometry_first_run_m_ = 0.0;
    }
    estimate_.odometry_first_run_m = odometry_first_run_m_;
    if (!(odometry_first_run_m_ >= options_.odometry_first_confirm_meters)) {
      ++estimate_.gate_rejections;
      estimate_.gate = LocalizerGate::kOdometryFirst;
      set_output_sigma();
      return true;
    }
    odometry_first_locked_ = true;
    estimate_.odometry_first_locked = true;
    if (options_.gate_enabled) {
      // The switch itself is the gate's first accepted fix.
      estimate_.d_m = grid_d_m_;
      out_anchor_var_m2_ = grid_var;
      out_travel_m_ = 0.0;
      estimate_.gate = LocalizerGate::kAccepted;
      set_output_sigma();
      return true;
    }
  }
  return false;
}

void Localizer::gate(double travel_since_last_m, double bz_gauss, double bz_sigma_gauss) {
  gate_travel_m_ = 0.0;
  const double mass = gate_peak_mass();
  const double c = grid_d_m_ - estimate_.d_m;
  const double l = out_travel_m_;
  const double gs = options_.gate_odometry_scale_sigma, gn = options_.gate_odometry_noise_sigma_meters;
  const double grid_var = grid_variance_m2_ + pending_variance_m2_;
  const double allowed = std::sqrt(grid_var + out_anchor_var_m2_ + gs * gs * l * l + gn * gn * l);
  estimate_.innovation_sigmas = allowed > 0.0 ? std::abs(c) / allowed : kNaN;
  update_gate_evidence(travel_since_last_m, bz_gauss, bz_sigma_gauss);
  LocalizerGate decision = gate_decision(mass, c, allowed);
  if (odometry_first_step(decision, c, travel_since_last_m, grid_var)) return;
  if (!options_.gate_enabled) {
    // Off: d is the grid's mean; the decision is recorded as what the gate would have done.
    estimate_.gate = decision;
    estimate_.d_m = grid_d_m_;
    out_anchor_var_m2_ = grid_var;
    out_travel_m_ = 0.0;
    return;
  }
  if (decision == LocalizerGate::kAccepted) {
    const double limit = options_.gate_max_correction_meters_per_meter * travel_since_last_m +
                         options_.gate_max_correction_step_meters;
    if (std::abs(c) <= limit) {
      estimate_.d_m = grid_d_m_;
      out_anchor_var_m2_ = grid_var;
    } else {
      const double step = c > 0.0 ? limit : -limit;
      estimate_.d_m += step;
      out_anchor_var_m2_ = grid_var + (c - step) * (c - step);
      decision = LocalizerGate::kRateLimited;
    }
    out_travel_m_ = 0.0;
  } else {
    ++estimate_.gate_rejections;
  }
  estimate_.gate = decision;
  set_output_sigma();
}

void Localizer::recenter() {
  const long n = static_cast<long>(p_.size());
  const long centre = (n - 1) / 2;
  const long k = std::lround((grid_d_m_ - origin_m_) / resolution_m_);
  const long shift = k - centre;
  if (shift == 0) return;
  for (long i = 0; i < n; ++i) {
    const long src = i + shift;
    scratch_[static_cast<std::size_t>(i)] =
        (src >= 0 && src < n) ? p_[static_cast<std::size_t>(src)] : 0.0;
  }
  double sum = 0.0;
  for (long i = 0; i < n; ++i) sum += scratch_[static_cast<std::size_t>(i)];
  if (!(sum > 0.0)) return;
  for (long i = 0; i < n; ++i) p_[static_cast<std::size_t>(i)] = scratch_[static_cast<std::size_t>(i)] / sum;
  origin_m_ += static_cast<double>(shift) * resolution_m_;
}

// d: posterior mean; sigma: posterior std plus the diffusion not yet folded in. (The mean was
// measured steadier than the mean of the mode on long featureless stretches, where the mode
// wanders with the noise: nav/README.md.)
void Localizer::summarize() {
  const std::size_t n = p_.size();
  double w = 0.0, m = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    w += p_[i];
    m += p_[i] * static_cast<double>(i);
  }
  const double mean_index = w > 0.0 ? m / w : 0.5 * static_cast<double>(n - 1);
  double var = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = static_cast<double>(i) - mean_index;
    var += p_[i] * e * e;
  }
  if (w > 0.0) var /= w;
  grid_d_m_ = origin_m_ + mean_index * resolution_m_;
  estimate_.grid_d_m = grid_d_m_;
  if (!options_.gate_enabled && odometry_first_locked_) estimate_.d_m = grid_d_m_;
  grid_variance_m2_ = var * resolution_m_ * resolution_m_;
  set_sigma(std::sqrt(grid_variance_m2_ + pending_variance_m2_));
  estimate_.odometry_scale = scale_;
}

void Localizer::record_fix(bool force) {
  if (!force && !(estimate_.grid_sigma_m <= options_.fix_sigma_meters)) return;
  const double x = estimate_.odometry_d_m, y = grid_d_m_;
  if (have_fix_) {
    const double cx = x - last_fix_odo_m_, cy = y - last_fix_d_m_;
    if (std::abs(cx) < options_.fix_min_spacing_meters) return;
    const double lambda =
        options_.scale_memory_meters > 0.0 ? std::exp(-std::abs(cx) / options_.scale_memory_meters)
                                           : 0.0;
    fit_w_ *= lambda;
    fit_x_ *= lambda;
    fit_y_ *= lambda;
    fit_xx_ *= lambda;
    fit_xy_ *= lambda;
    // Move the origin of the sums to the new fix.
    fit_xx_ = fit_xx_ - 2.0 * cx * fit_x_ + cx * cx * fit_w_;
    fit_xy_ = fit_xy_ - cx * fit_y_ - cy * fit_x_ + cx * cy * fit_w_;
    fit_x_ -= cx * fit_w_;
    fit_y_ -= cy * fit_w_;
  }
  fit_w_ += 1.0;  // the new fix sits at (0, 0)
  have_fix_ = true;
  last_fix_odo_m_ = x;
  last_fix_d_m_ = y;
  const double mx = fit_x_ / fit_w_, my = fit_y_ / fit_w_;
  const double var_x = fit_xx_ / fit_w_ - mx * mx;
  const double baseline = options_.scale_min_baseline_meters;
  if (var_x >= baseline * baseline && var_x > 0.0) {
    const double slope = (fit_xy_ / fit_w_ - mx * my) / var_x;
    const double lim = options_.max_scale_correction;
    scale_ = std::clamp(slope, 1.0 - lim, 1.0 + lim);
    estimate_.odometry_scale = scale_;
    // Standard error of the slope for fixes of about fix_sigma_meters.
    const double slope_sigma = options_.fix_sigma_meters / (std::sqrt(fit_w_ * var_x));
    scale_sigma_ = std::clamp(slope_sigma, options_.odometry_scale_sigma_floor,
                              std::max(options_.odometry_scale_sigma,
                                       options_.odometry_scale_sigma_floor));
  }
}

}  // namespace magnav::nav
