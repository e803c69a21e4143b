#include "nav/navigation_core.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "nav/angle_math.h"
#include "nav/compass_check.h"
#include "nav/navigation_core_cycle.h"
#include "nav/navigators.h"

namespace magnav::nav {
namespace {

constexpr std::size_t idx(NavigatorId id) { return static_cast<std::size_t>(id); }

// The navigator a single-navigator method drives with, or kNoWinner for dcs methods.
std::uint8_t single_navigator(Method m) {
  switch (m) {
    case Method::kOdometry: return static_cast<std::uint8_t>(NavigatorId::kOdometry);
    case Method::kGeometric: return static_cast<std::uint8_t>(NavigatorId::kGeometric);
    case Method::kMagnetic: return static_cast<std::uint8_t>(NavigatorId::kMagnetic);
    case Method::kMnpc: return static_cast<std::uint8_t>(NavigatorId::kMnpc);
    case Method::kDcs:
    case Method::kDcsHysteresis:
    case Method::kDcsRecovery: return kNoWinner;
  }
  return kNoWinner;
}

// A single method drives even when its readings are unreliable (the paper's comparison runs),
// but not without them: a stale sensor it needs stops it.
bool stale_reason(IneligibleReason r) {
  return r == IneligibleReason::kLidarStale || r == IneligibleReason::kMagnetometerStale ||
         r == IneligibleReason::kOdometryStale;
}

// One window's evidence: the node's g against the last scan's side (nothing of it before the
// first scan).
Evidence::Side side_evidence(double g_n_m, const LateralDistances::Side& scan, bool scanned) {
  Evidence::Side s;
  s.g_n_m = g_n_m;
  if (!scanned) return s;
  s.g_t_m = scan.g_m;
  s.rotation_rad = scan.rotation_rad;
  s.shift_m = scan.shift_m;
  s.gain = scan.gain;
  return s;
}

// Curvature of the taught path [rad/m] around d: heading change between the nodes at
// d -+ half_window_m over their distance; 0 at the route ends.
double path_curvature(const RouteMap& map, double d_m, double half_window_m) {
  const std::size_t a = map.nearest_index(d_m - half_window_m);
  const std::size_t b = map.nearest_index(d_m + half_window_m);
  if (b <= a) return 0.0;
  return heading_difference(map[b].theta_rad, map[a].theta_rad) / (map[b].d_m - map[a].d_m);
}

}  // namespace

NavigationCore::NavigationCore(const NavOptions& options)
    : options_(options),
      absent_min_lateral_m_(options.lateral.range_meters * std::cos(options.lateral.angle_radians)),
      localizer_(options.localizer, options.arbiter.bmax_gauss) {
  telemetry_.stop = StopReason::kNoRoute;
  const auto beams = static_cast<std::size_t>(std::max(0, options.expected_beam_count));
  dynamic_.configure(options.dynamic_returns, options.lateral, beams);
  filtered_scan_.ranges_m.reserve(beams);
  filtered_scan_.valid.reserve(beams);
}

std::optional<std::string> NavigationCore::set_route(std::shared_ptr<const RouteMap> route) {
  route_ = std::move(route);
  started_ = false;
  if (!route_) {
    route_error_ = "no route";
  } else {
    route_error_ = check_route(*route_, options_.compass_check);
  }
  if (!route_error_) start(kNaN);
  started_ = false;  // the first step (or an explicit start) begins the run
  return route_error_;
}

void NavigationCore::start(double stamp_s, double d0_m, std::optional<double> theta0_rad) {
  started_ = true;
  done_ = false;
  last_step_stamp_s_ = stamp_s;
  odometry_stamp_s_ = magnetometer_stamp_s_ = lidar_stamp_s_ = kNaN;
  magnetometer_ = MagnetometerSample{};
  lateral_ = LateralDistances{};
  obstacle_check_ = ObstacleCheck{};
  obstacle_ = false;
  obstacle_clear_since_s_ = kNaN;
  omega_radps_ = 0.0;
  winner_ = kNoWinner;
  eligible_since_s_.fill(kNaN);
  lateral_integral_m2_.fill(0.0);
  last_travel_d_m_ = kNaN;
  recovery_.reset();
  compass_bias_.reset();
  dynamic_.reset();
  pose_ = Pose2{};
  if (route_ && !route_error_) {
    const RouteNode& n = route_->nearest(d0_m);
    const double theta0 = theta0_rad.value_or(n.theta_rad);
    localizer_.reset(route_.get(), std::isfinite(d0_m) ? d0_m : 0.0, theta0);
    pose_ = Pose2{n.x_m, n.y_m, theta0};
  }
}

void NavigationCore::set_detail(const char* text) {
  std::strncpy(telemetry_.detail.data(), text, telemetry_.detail.size() - 1);
  telemetry_.detail.back() = '\0';
}

void NavigationCore::stop(StopReason reason, const char* detail) {
  telemetry_.stop = reason;
  telemetry_.command = Command{};
  omega_radps_ = 0.0;
  if (detail != nullptr && telemetry_.detail[0] == '\0') set_detail(detail);
}

bool NavigationCore::validate_frame(const SensorFrame& f) {
  if (!std::isfinite(f.stamp_s)) {
    stop(StopReason::kInvalidInput, "frame stamp_s is not finite");
    return false;
  }
  if (std::isfinite(last_step_stamp_s_) && f.stamp_s < last_step_stamp_s_) {
    std::snprintf(telemetry_.detail.data(), telemetry_.detail.size(),
                  "frame time went backwards by %.6g s", last_step_stamp_s_ - f.stamp_s);
    stop(StopReason::kTimeBackwards, nullptr);
    return false;
  }
  return true;
}

const Telemetry& NavigationCore::step(const SensorFrame& frame) {
  Telemetry& t = telemetry_;
  t.stop = StopReason::kNone;
  t.detail[0] = '\0';
  t.stamp_s = frame.stamp_s;
  t.method = method_;
  t.command = Command{};

  if (!route_) {
    stop(StopReason::kNoRoute, "no route set");
    return t;
  }
  if (route_error_) {
    stop(StopReason::kInvalidRoute, route_error_->c_str());
    return t;
  }
  if (!validate_frame(frame)) return t;
  if (!started_) start(frame.stamp_s);

  Cycle c;
  c.stamp_s = frame.stamp_s;
  if (frame.odometry) ingest_odometry(*frame.odometry, c);
  if (frame.magnetometer) ingest_magnetometer(*frame.magnetometer, c);
  locate(c);
  if (frame.scan) c.new_scan = ingest_scan(*frame.scan, c);
  update_obstacle(c);
  advance_travel(c);
  report_localization(c);
  gather_evidence(c);
  assess_evidence(c);
  apply_recovery(c);
  learn_compass_bias(c);
  report_evidence(c);
  run_navigators(c);
  report_navigators(c);
  arbitrate(c);
  const double dt = std::isfinite(last_step_stamp_s_) ? frame.stamp_s - last_step_stamp_s_ : 0.0;
  last_step_stamp_s_ = frame.stamp_s;
  if (stop_if_needed(c)) return t;
  drive(c.outs[c.winner].omega_radps, dt);
  return t;
}

// Odometric forward travel of this cycle (floored at 0: the paper only drives forward).
void NavigationCore::advance_travel(Cycle& c) {
  const LocalizerEstimate& est = *c.est;
  c.travel_m = std::isfinite(last_travel_d_m_) ? std::max(0.0, est.odometry_d_m - last_travel_d_m_) : 0.0;
  last_travel_d_m_ = est.odometry_d_m;
  if (method_ == Method::kDcsRecovery) recovery_.advance(c.travel_m, wrap_pi(est.theta_rad - c.node->theta_rad));
}

// The map node.
void NavigationCore::report_localization(const Cycle& c) {
  Telemetry& t = telemetry_;
  const LocalizerEstimate& est = *c.est;
  t.node_index = static_cast<std::uint32_t>(c.node_index);
  t.d_m = est.d_m;
  t.d_sigma_m = est.d_sigma_m;
  t.theta_rad = est.theta_rad;
  t.localization_confidence = est.confidence;
  t.pose_estimate = pose_;
  t.odometry_d_m = est.odometry_d_m;
  t.grid_d_m = est.grid_d_m;
  t.grid_sigma_m = est.grid_sigma_m;
  t.peak_mass = est.peak_mass;
  t.innovation_sigmas = est.innovation_sigmas;
  t.localizer_gate = est.gate;
  t.odometry_first_log_ratio = est.odometry_first_log_ratio;
}

// The cycle's evidence (nav/evidence.h), built once: the node's map values against the last
// accepted samples. Before the first scan a side holds only the map's g.
void NavigationCore::gather_evidence(Cycle& c) const {
  const RouteNode& node = *c.node;
  auto age = [&](double stamp) {
    return std::isfinite(stamp) ? std::max(0.0, c.stamp_s - stamp) : kNaN;
  };
  const bool scanned = std::isfinite(lidar_stamp_s_);
  Evidence& e = c.evidence;
  e.theta_n_rad = node.theta_rad;
  e.theta_t_rad = c.est->theta_rad;
  e.theta_y_n_rad = node.theta_y_rad;
  e.theta_y_t_rad = magnetometer_.theta_y_rad;
  e.bz_n_gauss = node.bz_gauss;
  e.bz_t_gauss = magnetometer_.bz_gauss;
  e.left = side_evidence(node.gl_m, lateral_.left, scanned);
  e.right = side_evidence(node.gr_m, lateral_.right, scanned);
  e.odometry_age_s = age(odometry_stamp_s_);
  e.magnetometer_age_s = age(magnetometer_stamp_s_);
  e.lidar_age_s = age(lidar_stamp_s_);
}

// The arbiter's assessment of the evidence.
void NavigationCore::assess_evidence(Cycle& c) const {
  c.a = assess(c.evidence, options_.arbiter, absent_min_lateral_m_);
}

// Extension dcs_recovery (nav/recovery.h): where the paper's LIDAR rule fails, a consistent
// re-acquired offset makes the LIDAR navigators eligible again (their other sensors permitting).
void NavigationCore::apply_recovery(Cycle& c) {
  Telemetry& t = telemetry_;
  const Evidence::Side& l = c.evidence.left;
  const Evidence::Side& r = c.evidence.right;
  ArbiterAssessment& a = c.a;
  t.recovery = RecoveryTelemetry{};
  if (method_ != Method::kDcsRecovery) return;
  const RecoveryOptions& ro = options_.recovery;
  if (c.new_scan) {
    const bool lp = std::isfinite(l.g_n_m) && std::isfinite(l.g_t_m) && l.gain > 0.0;
    const bool rp = std::isfinite(r.g_n_m) && std::isfinite(r.g_t_m) && r.gain > 0.0;
    recovery_.add_scan(lp ? (l.g_n_m - l.g_t_m) / l.gain : kNaN,
                       rp ? (r.g_t_m - r.g_n_m) / r.gain : kNaN, ro);
  }
  if (a.lidar_fresh && !a.lidar_reliable) {
    recovery_.assess(ro, &t.recovery);
    if (t.recovery.state == RecoveryState::kActive) {
      c.recovered_offset_m = t.recovery.offset_m;
      const std::size_t g = idx(NavigatorId::kGeometric), m = idx(NavigatorId::kMnpc);
      if (a.odometry_fresh) c.recovered[g] = true;
      if (a.magnetometer_fresh && a.magnetometer_reliable) c.recovered[m] = true;
      for (std::size_t i : {g, m}) {
        if (!c.recovered[i]) continue;
        a.navigators[i].eligible = true;  // why_not keeps the paper's reason
        a.priority[i] = a.alpha[i];
      }
    }
  } else {
    t.recovery.state = RecoveryState::kNotNeeded;
    t.recovery.lateral_motion_m = recovery_.lateral_motion_m();
    if (a.lidar_fresh && a.lidar_reliable) recovery_.accept(lateral_offset(c.evidence));
  }
}

// Extension dcs_recovery (nav/compass_bias.h): the compass against the map where the paper's
// rules accept both the magnetometer and the scan. The innovation is the raw compass's, never the
// corrected one.
void NavigationCore::learn_compass_bias(const Cycle& c) {
  telemetry_.compass_bias = CompassBiasTelemetry{};
  if (method_ != Method::kDcsRecovery) return;
  const ArbiterAssessment& a = c.a;
  const Evidence& e = c.evidence;
  const bool compass = a.magnetometer_fresh && a.magnetometer_reliable &&
                       std::isfinite(e.theta_y_t_rad) && std::isfinite(e.theta_y_n_rad);
  const double innovation = compass ? heading_difference(e.theta_y_t_rad, e.theta_y_n_rad) : kNaN;
  const double offset = a.lidar_fresh && a.lidar_reliable ? lateral_offset(e) : kNaN;
  compass_bias_.update(c.travel_m, innovation, offset, options_.compass_bias);
  telemetry_.compass_bias = compass_bias_.telemetry();
}

void NavigationCore::report_evidence(const Cycle& c) {
  Telemetry& t = telemetry_;
  const ArbiterAssessment& a = c.a;
  t.evidence = c.evidence;
  t.pm = a.pm;
  t.dgl_m = a.dgl_m;
  t.dgr_m = a.dgr_m;
  t.lidar_reliable = a.lidar_fresh && a.lidar_reliable;
  t.magnetometer_reliable = a.magnetometer_fresh && a.magnetometer_reliable;
  t.obstacle = obstacle_;
  t.obstacle_distance_m = std::isfinite(lidar_stamp_s_) ? obstacle_check_.nearest_m : kNaN;
  t.obstacle_points = std::isfinite(lidar_stamp_s_) ? obstacle_check_.points : 0;
}

// Every navigator runs every cycle, on the same snapshot.
void NavigationCore::run_navigators(Cycle& c) {
  const LocalizerEstimate& est = *c.est;
  NavigatorInputs ni;
  ni.evidence = c.evidence;
  ni.lateral_override_m = c.recovered_offset_m;
  if (method_ == Method::kDcsRecovery) {
    ni.compass_bias_rad = compass_bias_.bias_rad();
    ni.compass_bias_for_mnpc = options_.compass_bias.apply_to_mnpc;
  }
  const ControlOptions& co = options_.control;
  ni.path_turn_rate_radps =
      co.curvature_feedforward_gain * co.speed_mps *
      path_curvature(*route_, est.d_m + co.curvature_preview_meters, co.curvature_half_window_meters);
  telemetry_.path_turn_rate_radps = ni.path_turn_rate_radps;
  auto& outs = c.outs;
  outs[idx(NavigatorId::kOdometry)] = odometry_navigator(ni, co);
  ni.lateral_integral_m2 = lateral_integral_m2_[idx(NavigatorId::kGeometric)];
  outs[idx(NavigatorId::kGeometric)] = geometric_navigator(ni, co);
  ni.lateral_integral_m2 = 0.0;
  outs[idx(NavigatorId::kMagnetic)] = magnetic_navigator(ni, co);
  ni.lateral_integral_m2 = lateral_integral_m2_[idx(NavigatorId::kMnpc)];
  outs[idx(NavigatorId::kMnpc)] = mnpc_navigator(ni, co);
  integrate_lateral_offsets(c);
}

// Integral action: each lateral navigator integrates, over odometric travel, the offset it
// measured while its own readings were reliable (the paper's rule, not a recovery); it holds the
// integral otherwise. Bounded so that its term never exceeds max_lateral_integral_correction_rad
// (anti-windup).
void NavigationCore::integrate_lateral_offsets(const Cycle& c) {
  const ControlOptions& co = options_.control;
  if (!(co.lateral_integral_gain_rad_per_square_meter > 0.0)) return;
  const double bound = co.max_lateral_integral_correction_rad / co.lateral_integral_gain_rad_per_square_meter;
  for (NavigatorId id : {NavigatorId::kGeometric, NavigatorId::kMnpc}) {
    const std::size_t i = idx(id);
    if (!c.a.navigators[i].eligible || c.recovered[i] || !std::isfinite(c.outs[i].lateral_offset_m)) continue;
    lateral_integral_m2_[i] =
        std::clamp(lateral_integral_m2_[i] + c.outs[i].lateral_offset_m * c.travel_m, -bound, bound);
  }
}

void NavigationCore::report_navigators(const Cycle& c) {
  const ArbiterAssessment& a = c.a;
  for (std::size_t i = 0; i < kNavigatorCount; ++i) {
    NavigatorTelemetry& nt = telemetry_.navigators[i];
    nt.omega_radps = c.outs[i].omega_radps;
    nt.deflection = c.outs[i].deflection;
    nt.lateral_offset_m = c.outs[i].lateral_offset_m;
    nt.integral_correction_rad = c.outs[i].integral_correction_rad;
    nt.alpha = a.alpha[i];
    nt.priority = a.priority[i];
    nt.eligible = a.navigators[i].eligible;
    nt.why_not = a.navigators[i].why_not;
    nt.why_not_value = a.navigators[i].value;
    nt.why_not_threshold = a.navigators[i].threshold;
    nt.recovered = c.recovered[i];
    if (nt.eligible) {
      if (!std::isfinite(eligible_since_s_[i])) eligible_since_s_[i] = c.stamp_s;
    } else {
      eligible_since_s_[i] = kNaN;
    }
  }
}

// The management module.
void NavigationCore::arbitrate(Cycle& c) {
  const ArbiterAssessment& a = c.a;
  std::uint8_t winner = kNoWinner;
  const std::uint8_t single = single_navigator(method_);
  if (single != kNoWinner) {
    winner = stale_reason(a.navigators[single].why_not) ? kNoWinner : single;
  } else if (method_ == Method::kDcsHysteresis) {
    std::array<double, kNavigatorCount> eligible_for{};
    for (std::size_t i = 0; i < kNavigatorCount; ++i) {
      eligible_for[i] =
          std::isfinite(eligible_since_s_[i]) ? c.stamp_s - eligible_since_s_[i] : 0.0;
    }
    winner = hysteresis_winner(a, winner_, eligible_for, options_.arbiter.hysteresis_dwell_seconds);
  } else {
    winner = highest_priority(a);
  }
  telemetry_.winner = winner;
  winner_ = winner;
  c.winner = winner;
}

// Stops, most fundamental first; true: the robot is stopped this cycle.
bool NavigationCore::stop_if_needed(const Cycle& c) {
  Telemetry& t = telemetry_;
  if (done_ || c.est->d_m >= route_->length_m() - options_.route_end_tolerance_meters) {
    done_ = true;
  }
  t.done = done_;
  if (c.invalid != nullptr) {
    stop(c.backwards ? StopReason::kTimeBackwards : StopReason::kInvalidInput, c.invalid);
    return true;
  }
  if (!c.a.odometry_fresh) {
    std::snprintf(t.detail.data(), t.detail.size(), "no odometry for %.3g s (timeout %.3g s)",
                  c.evidence.odometry_age_s, options_.arbiter.odometry_timeout_seconds);
    stop(StopReason::kOdometryStale, nullptr);
    return true;
  }
  if (done_) {
    stop(StopReason::kRouteEnd, "reached the end of the route");
    return true;
  }
  if (obstacle_) {
    stop(StopReason::kObstacle, "obstacle in the front box");
    return true;
  }
  if (c.winner == kNoWinner) {
    stop(StopReason::kNoEligibleNavigator, "the method's navigator has no fresh readings");
    return true;
  }
  return false;
}

// Drive: constant speed, the winner's omega, slew-limited.
void NavigationCore::drive(double proposed_omega_radps, double dt_s) {
  const double max_step = options_.control.max_omega_rate_radps2 * std::max(0.0, dt_s);
  double omega = omega_radps_ + std::clamp(proposed_omega_radps - omega_radps_, -max_step, max_step);
  if (!std::isfinite(omega)) omega = 0.0;
  omega = std::clamp(omega, -options_.control.max_omega_radps, options_.control.max_omega_radps);
  omega_radps_ = omega;
  telemetry_.command = Command{options_.control.speed_mps, omega};
}

}  // namespace magnav::nav
