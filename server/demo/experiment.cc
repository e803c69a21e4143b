#include "server/demo/experiment.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <optional>

#include "nav/navigation_core.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::demo {

std::string_view to_string(Outcome o) {
  switch (o) {
    case Outcome::kCompleted: return "completed";
    case Outcome::kLeftPath: return "left_path";
    case Outcome::kCollided: return "collided";
    case Outcome::kTimedOut: return "timed_out";
    case Outcome::kStalled: return "stalled";
    case Outcome::kEndedShort: return "ended_short";
    case Outcome::kNotEvaluated: return "not_evaluated";
  }
  return "?";
}

void ErrorStats::add(double abs_error, double w) {
  if (!std::isfinite(abs_error)) return;
  max = std::max(max, abs_error);
  if (w <= 0.0) return;
  weight += w;
  sum += w * abs_error;
  sum_sq += w * abs_error * abs_error;
  if (histogram.empty()) histogram.assign(kBins, 0.0);
  const double bin = std::floor(std::max(0.0, abs_error) / kBinWidthMeters);
  histogram[static_cast<std::size_t>(std::min(bin, static_cast<double>(kBins - 1)))] += w;
}

void ErrorStats::merge(const ErrorStats& o) {
  weight += o.weight;
  sum += o.sum;
  sum_sq += o.sum_sq;
  max = std::max(max, o.max);
  if (o.histogram.empty()) return;
  if (histogram.empty()) histogram.assign(kBins, 0.0);
  for (std::size_t i = 0; i < histogram.size(); ++i) histogram[i] += o.histogram[i];
}

double ErrorStats::quantile(double q) const {
  if (weight <= 0.0 || histogram.empty() || !(q >= 0.0 && q <= 1.0)) return nav::kNaN;
  const double target = q * weight;
  double cumulative = 0.0;
  for (std::size_t i = 0; i < histogram.size(); ++i) {
    cumulative += histogram[i];
    if (cumulative >= target && histogram[i] > 0.0) {
      if (i + 1 == histogram.size()) return max;  // the open last bin
      return std::min(max, static_cast<double>(i + 1) * kBinWidthMeters);
    }
  }
  return max;
}

double ErrorStats::mean() const { return weight > 0.0 ? sum / weight : nav::kNaN; }

double ErrorStats::stddev() const {
  if (weight <= 0.0) return nav::kNaN;
  const double m = sum / weight;
  return std::sqrt(std::max(0.0, sum_sq / weight - m * m));
}

std::uint64_t repeat_sim_seed(std::uint64_t s) {
  // splitmix64 of the seed with a fixed stream constant.
  std::uint64_t z = s + 0x9e3779b97f4a7c15ull * 3;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

namespace {

double trajectory_length(const std::vector<nav::Pose2>& poses) {
  double len = 0.0;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    len += std::hypot(poses[i].x_m - poses[i - 1].x_m, poses[i].y_m - poses[i - 1].y_m);
  }
  return len;
}

// world = a * b for planar rigid transforms.
nav::Pose2 compose(const nav::Pose2& a, const nav::Pose2& b) {
  const double c = std::cos(a.theta_rad), s = std::sin(a.theta_rad);
  return {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m, a.theta_rad + b.theta_rad};
}

nav::Pose2 inverse(const nav::Pose2& a) {
  const double c = std::cos(a.theta_rad), s = std::sin(a.theta_rad);
  return {-(c * a.x_m + s * a.y_m), -(-s * a.x_m + c * a.y_m), -a.theta_rad};
}

}  // namespace

TaughtRoute teach_route(std::shared_ptr<const sim::Scenario> scenario,
                        const nav::NavOptions& nav_options, std::uint64_t seed,
                        double max_duration_s) {
  TaughtRoute t;
  t.seed = seed;
  try {
    sim::TeachResult r = sim::run_teach(std::move(scenario), nav_options, seed, max_duration_s);
    t.duration_s = r.duration_s;
    t.error = r.error;
    if (t.error.empty()) {
      if (auto why = r.map.validate()) t.error = "taught map invalid: " + *why;
    }
    if (t.error.empty() && r.true_trajectory.size() < 2) t.error = "teach run has no true trajectory";
    t.true_length_m = trajectory_length(r.true_trajectory);
    t.map = std::make_shared<const nav::RouteMap>(std::move(r.map));
    t.true_trajectory = std::move(r.true_trajectory);
  } catch (const std::exception& e) {
    t.error = std::string("teach run failed: ") + e.what();
  } catch (...) {
    t.error = "teach run failed: unknown exception";
  }
  return t;
}

namespace {

// Ends a repeat run from ground truth: collision, left the path, the core's route end
// (completed or short), timeout, stall.
struct RepeatJudge {
  const EvaluationOptions& eval;
  double route_length_m = 0.0;
  double t0 = 0.0;
  double timeout_s = 0.0;
  nav::Pose2 stall_anchor{};
  double stall_anchor_t = 0.0;

  // Whether the run ends after this cycle (r's outcome and detail then say how).
  bool ended(const nav::Telemetry& tel, const drivers::GroundTruth& truth, double t, RunResult* r) {
    const double lat = truth.lateral_error_m;
    const nav::Pose2& pose = truth.pose;
    if (truth.collided) {
      r->outcome = Outcome::kCollided;
      r->detail = "collision at along " + std::to_string(truth.along_m) + " m";
      return true;
    }
    if (std::isfinite(lat) && std::abs(lat) > eval.left_path_limit_meters) {
      r->outcome = Outcome::kLeftPath;
      r->detail = "lateral error " + std::to_string(lat) + " m at along " +
                  std::to_string(truth.along_m) + " m";
      return true;
    }
    if (tel.done) {
      if (truth.along_m >= route_length_m - eval.completion_tolerance_meters) {
        r->outcome = Outcome::kCompleted;
        r->detail = "route end";
      } else {
        r->outcome = Outcome::kEndedShort;
        r->detail = "core reported route end at true along " + std::to_string(truth.along_m) +
                    " m of " + std::to_string(route_length_m) + " m";
      }
      return true;
    }
    if (t - t0 > timeout_s) {
      r->outcome = Outcome::kTimedOut;
      r->detail = "after " + std::to_string(timeout_s) + " s at along " +
                  std::to_string(truth.along_m) + " m";
      return true;
    }
    if (std::hypot(pose.x_m - stall_anchor.x_m, pose.y_m - stall_anchor.y_m) >
            eval.stall_distance_meters || r->cycles == 1) {
      stall_anchor = pose;
      stall_anchor_t = t;
    } else if (t - stall_anchor_t > eval.stall_timeout_seconds) {
      r->outcome = Outcome::kStalled;
      r->detail = "no motion for " + std::to_string(eval.stall_timeout_seconds) +
                  " s at along " + std::to_string(truth.along_m) + " m, stop reason " +
                  std::string(nav::to_string(tel.stop));
      const std::string why(tel.detail.data(), strnlen(tel.detail.data(), tel.detail.size()));
      if (!why.empty()) r->detail += " (" + why + ")";
      return true;
    }
    return false;
  }
};

// One row of the run's time series (CSV, database); t_rel_s since the start of the run.
RunSample make_sample(const nav::Telemetry& tel, const drivers::GroundTruth& truth, double t_rel_s,
                      const nav::Pose2& teach_to_world) {
  RunSample s;
  s.t_s = t_rel_s;
  s.d_est_m = tel.d_m;
  s.along_true_m = truth.along_m;
  s.x_true_m = truth.pose.x_m;
  s.y_true_m = truth.pose.y_m;
  s.theta_true_rad = truth.pose.theta_rad;
  const nav::Pose2 est = compose(teach_to_world, tel.pose_estimate);
  s.x_est_m = est.x_m;
  s.y_est_m = est.y_m;
  s.pose_estimate = tel.pose_estimate;
  s.node_index = tel.node_index;
  s.confidence = tel.localization_confidence;
  s.dgl_m = tel.dgl_m;
  s.dgr_m = tel.dgr_m;
  s.lateral_error_m = truth.lateral_error_m;
  s.bz_t_gauss = tel.evidence.bz_t_gauss;
  s.bz_n_gauss = tel.evidence.bz_n_gauss;
  s.pm = tel.pm;
  s.theta_y_t_rad = tel.evidence.theta_y_t_rad;
  s.theta_y_n_rad = tel.evidence.theta_y_n_rad;
  s.theta_est_rad = tel.theta_rad;
  s.gl_t_m = tel.evidence.left.g_t_m;
  s.gl_n_m = tel.evidence.left.g_n_m;
  s.gr_t_m = tel.evidence.right.g_t_m;
  s.gr_n_m = tel.evidence.right.g_n_m;
  for (int i = 0; i < nav::kNavigatorCount; ++i) s.priority[i] = tel.navigators[i].priority;
  s.winner = tel.winner;
  s.v_mps = tel.command.v_mps;
  s.omega_radps = tel.command.omega_radps;
  s.stop = tel.stop;
  s.min_clearance_m = truth.min_clearance_m;
  s.compass_bias_state = tel.compass_bias.state;
  s.compass_bias_rad = tel.compass_bias.bias_rad;
  s.compass_learned_bias_rad = tel.compass_bias.learned_bias_rad;
  s.compass_window_bias_rad = tel.compass_bias.window_bias_rad;
  s.compass_since_learned_m = tel.compass_bias.travel_since_learned_m;
  s.moved_in_returns = tel.dynamic_returns.moved_in;
  s.recovery_state = tel.recovery.state;
  s.recovery_offset_m = tel.recovery.offset_m;
  return s;
}

// The cycles of one repeat run until it ends; r's counts, errors and outcome filled in.
void drive_repeat(sim::Simulator& sim, nav::NavigationCore& core, const RepeatSpec& spec,
                  const nav::NavOptions& nav_options, const EvaluationOptions& eval, RunResult& r,
                  const std::function<void()>& report_progress) {
  const TaughtRoute& route = *spec.route;
  // The core's pose estimate lives on the teach run's odometric frame, whose node 0 is where
  // the true teach trajectory starts.
  const nav::RouteNode& n0 = (*route.map)[0];
  const nav::Pose2 teach_to_world =
      compose(route.true_trajectory.front(), inverse(nav::Pose2{n0.x_m, n0.y_m, n0.theta_rad}));
  const double speed = std::max(nav_options.control.speed_mps, 0.01);
  const double t0 = sim.time_s();
  RepeatJudge judge{eval, route.true_length_m, t0,
                    eval.timeout_factor * route.true_length_m / speed + eval.timeout_margin_seconds, {}, t0};
  const double sample_period = eval.sample_rate_hz > 0.0 ? 1.0 / eval.sample_rate_hz : 0.0;
  double next_sample_t = t0;
  nav::Command cmd{};
  nav::SensorFrame frame;
  std::optional<nav::Pose2> prev_pose;
  std::uint8_t prev_winner = nav::kNoWinner;  // raw winner of the previous cycle
  nav::RunCounter counter;
  bool first = true;
  for (;;) {
    if (!sim.cycle(cmd, &frame)) {
      r.outcome = Outcome::kNotEvaluated;
      r.detail = "simulator failed: " + sim.error();
      return;
    }
    const nav::Telemetry& tel = core.step(frame);
    cmd = tel.command;
    const std::optional<drivers::GroundTruth> truth = sim.truth();
    if (!truth) {
      r.outcome = Outcome::kNotEvaluated;
      r.detail = "simulator gives no ground truth";
      return;
    }
    ++r.cycles;
    const double t = sim.time_s();
    r.duration_s = t - t0;
    const nav::Pose2& pose = truth->pose;
    const double ds = prev_pose ? std::hypot(pose.x_m - prev_pose->x_m, pose.y_m - prev_pose->y_m) : 0.0;
    prev_pose = pose;
    r.distance_m += ds;
    r.progress_m = truth->along_m;
    // The motion of this cycle is the previous command's (nav/run_counts.h).
    counter.add(tel, tel.command, sim.period_s(), ds);
    r.counts = counter.counts();
    r.lateral.add(std::abs(truth->lateral_error_m), ds);
    r.along.add(std::abs(tel.d_m - truth->along_m), ds);
    if (std::isfinite(truth->min_clearance_m)) {
      r.min_clearance_m = std::isfinite(r.min_clearance_m)
                              ? std::min(r.min_clearance_m, truth->min_clearance_m)
                              : truth->min_clearance_m;
    }
    if (first || tel.winner != prev_winner) {
      r.transitions.push_back({t, tel.d_m, truth->along_m, first ? nav::kNoWinner : prev_winner,
                               tel.winner});
    }
    if (spec.keep_samples && t + 1e-9 >= next_sample_t) {
      next_sample_t += sample_period;
      if (next_sample_t < t) next_sample_t = t + sample_period;
      r.samples.push_back(make_sample(tel, *truth, t - t0, teach_to_world));
    }
    prev_winner = tel.winner;
    first = false;
    report_progress();
    if (judge.ended(tel, *truth, t, &r)) return;
  }
}

}  // namespace

RunResult run_repeat(const RepeatSpec& spec, const nav::NavOptions& nav_options,
                     const EvaluationOptions& eval, std::atomic<double>* progress_m) {
  RunResult r;
  r.kind = spec.kind;
  r.method = spec.method;
  r.seed = spec.seed;
  r.sim_seed = spec.sim_seed;
  r.day = spec.day;
  double reported_m = 0.0;
  auto report_progress = [&](bool force) {
    if (progress_m == nullptr) return;
    if (force || r.distance_m - reported_m > 1.0) {
      progress_m->fetch_add(r.distance_m - reported_m, std::memory_order_relaxed);
      reported_m = r.distance_m;
    }
  };
  try {
    if (!spec.route || !spec.route->map || !spec.route->error.empty()) {
      r.detail = "no taught route" + (spec.route ? ": " + spec.route->error : std::string());
      return r;
    }
    const TaughtRoute& route = *spec.route;
    r.route_length_m = route.true_length_m;

    sim::SimOptions so;
    so.day = spec.day;
    so.seed = spec.sim_seed;
    sim::Simulator sim(spec.scenario, so);
    sim.set_reference_trajectory(route.true_trajectory);

    nav::NavigationCore core(nav_options);
    if (auto why = core.set_route(route.map)) {
      r.detail = "route rejected by the core: " + *why;
      return r;
    }
    core.set_method(spec.method);
    core.start(sim.time_s());
    drive_repeat(sim, core, spec, nav_options, eval, r, [&] { report_progress(false); });
  } catch (const std::exception& e) {
    r.outcome = Outcome::kNotEvaluated;
    r.detail = std::string("run failed: ") + e.what();
  } catch (...) {
    r.outcome = Outcome::kNotEvaluated;
    r.detail = "run failed: unknown exception";
  }
  report_progress(true);
  return r;
}

}  // namespace magnav::demo
