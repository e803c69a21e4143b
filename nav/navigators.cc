#include "nav/navigators.h"

#include <algorithm>
#include <cmath>

#include "nav/angle_math.h"

namespace magnav::nav {

double lateral_offset(double gl_n_m, double gl_t_m, double gr_n_m, double gr_t_m,
                      double gl_gain, double gr_gain) {
  double sum = 0.0;
  int count = 0;
  if (std::isfinite(gl_n_m) && std::isfinite(gl_t_m) && gl_gain > 0.0) {
    sum += (gl_n_m - gl_t_m) / gl_gain;
    ++count;
  }
  if (std::isfinite(gr_n_m) && std::isfinite(gr_t_m) && gr_gain > 0.0) {
    sum += (gr_t_m - gr_n_m) / gr_gain;
    ++count;
  }
  return count > 0 ? sum / count : kNaN;
}

double lateral_offset(const Evidence& e) {
  return lateral_offset(e.left.g_n_m, e.left.g_t_m, e.right.g_n_m, e.right.g_t_m, e.left.gain,
                        e.right.gain);
}

double integral_correction(double lateral_integral_m2, const ControlOptions& c) {
  if (!std::isfinite(lateral_integral_m2)) return 0.0;
  return std::clamp(-c.lateral_integral_gain_rad_per_square_meter * lateral_integral_m2,
                    -c.max_lateral_integral_correction_rad, c.max_lateral_integral_correction_rad);
}

double control_law(double heading_error_rad, double lateral_offset_m, const ControlOptions& c,
                   double feedforward_radps, double integral_correction_rad) {
  double correction = std::isfinite(integral_correction_rad) ? integral_correction_rad : 0.0;
  if (std::isfinite(lateral_offset_m)) correction += -c.lateral_gain_rad_per_meter * lateral_offset_m;
  correction = std::clamp(correction, -c.max_lateral_correction_rad, c.max_lateral_correction_rad);
  const double heading = std::isfinite(heading_error_rad) ? heading_error_rad : 0.0;
  const double ff = std::isfinite(feedforward_radps) ? feedforward_radps : 0.0;
  return std::clamp(c.heading_gain_per_second * (heading + correction) + ff, -c.max_omega_radps,
                    c.max_omega_radps);
}

namespace {
double difference(double a, double b) {
  return std::isfinite(a) && std::isfinite(b) ? a - b : kNaN;
}
}  // namespace

NavigatorOutput odometry_navigator(const NavigatorInputs& in, const ControlOptions& c) {
  const Evidence& ev = in.evidence;
  NavigatorOutput out;
  out.heading_error_rad = wrap_pi(ev.theta_n_rad - ev.theta_t_rad);
  out.deflection = {out.heading_error_rad, kNaN, kNaN};
  out.omega_radps = control_law(out.heading_error_rad, kNaN, c, in.path_turn_rate_radps);
  return out;
}

NavigatorOutput geometric_navigator(const NavigatorInputs& in, const ControlOptions& c) {
  const Evidence& ev = in.evidence;
  NavigatorOutput out;
  out.heading_error_rad = wrap_pi(ev.theta_n_rad - ev.theta_t_rad);
  out.deflection = {difference(ev.left.g_n_m, ev.left.g_t_m),
                    difference(ev.right.g_t_m, ev.right.g_n_m), out.heading_error_rad};
  out.lateral_offset_m =
      std::isfinite(in.lateral_override_m) ? in.lateral_override_m : lateral_offset(ev);
  out.integral_correction_rad = integral_correction(in.lateral_integral_m2, c);
  out.omega_radps = control_law(out.heading_error_rad, out.lateral_offset_m, c,
                                in.path_turn_rate_radps, out.integral_correction_rad);
  return out;
}

NavigatorOutput magnetic_navigator(const NavigatorInputs& in, const ControlOptions& c) {
  const Evidence& ev = in.evidence;
  NavigatorOutput out;
  const double e = difference(ev.theta_y_n_rad, ev.theta_y_t_rad - in.compass_bias_rad);
  out.heading_error_rad = std::isfinite(e) ? wrap_pi(e) : kNaN;
  out.deflection = {out.heading_error_rad, kNaN, kNaN};
  out.omega_radps = control_law(out.heading_error_rad, kNaN, c, in.path_turn_rate_radps);
  return out;
}

NavigatorOutput mnpc_navigator(const NavigatorInputs& in, const ControlOptions& c) {
  const Evidence& ev = in.evidence;
  NavigatorOutput out;
  const double bias = in.compass_bias_for_mnpc ? in.compass_bias_rad : 0.0;
  const double e = difference(ev.theta_y_n_rad, ev.theta_y_t_rad - bias);
  out.heading_error_rad = std::isfinite(e) ? wrap_pi(e) : kNaN;
  out.deflection = {out.heading_error_rad, difference(ev.left.g_n_m, ev.left.g_t_m),
                    difference(ev.right.g_t_m, ev.right.g_n_m)};
  out.lateral_offset_m =
      std::isfinite(in.lateral_override_m) ? in.lateral_override_m : lateral_offset(ev);
  out.integral_correction_rad = integral_correction(in.lateral_integral_m2, c);
  out.omega_radps = control_law(out.heading_error_rad, out.lateral_offset_m, c,
                                in.path_turn_rate_radps, out.integral_correction_rad);
  return out;
}

}  // namespace magnav::nav
