#pragma once
// method.md §5: the four navigators (paper eqs. 1-4) and the control law they share.
// Each returns its deflection vector and the angular velocity that drives it to zero.
// Signs: angles counter-clockwise; a positive lateral offset means the robot is LEFT of the
// taught path, so the command turns right (negative omega).
#include <array>

#include "nav/evidence.h"
#include "nav/options.h"
#include "nav/types.h"

namespace magnav::nav {

// What a navigator sees at node n (map) and now (t), and the steering terms the core keeps.
struct NavigatorInputs {
  // The cycle's evidence (nav/evidence.h): headings, azimuths, both windows' g (NaN = absent)
  // and their front-edge gains (each side's offset is its g difference divided by its gain; a
  // side with gain 0, or NaN before the first scan, carries no offset; 1 = the paper).
  Evidence evidence;
  // Feed-forward: the taught path's own turn rate at the commanded speed [rad/s], from the map's
  // theta_n (not a sensor reading); 0 = pure feedback. The same for every navigator.
  double path_turn_rate_radps = 0.0;
  // The integral of the lateral offset over travel distance [m*m] kept by the navigator that uses
  // lateral offsets (NavigationCore integrates it); 0 = none.
  double lateral_integral_m2 = 0.0;
  // Extension `dcs_recovery`: when finite, the geometric and MNPC navigators steer by this lateral
  // offset [m] (the re-acquired one, nav/recovery.h) instead of the windows' differences; the
  // deflection vector stays the paper's differences. NaN: the paper's.
  double lateral_override_m = kNaN;
  // Extension `dcs_recovery` (nav/compass_bias.h): the compass bias [rad] the magnetic navigator
  // (and MNPC, compass_bias.apply_to_mnpc) take out of theta_y,t; 0: the paper's.
  double compass_bias_rad = 0.0;
  bool compass_bias_for_mnpc = false;
};

struct NavigatorOutput {
  std::array<double, 3> deflection{kNaN, kNaN, kNaN};
  double heading_error_rad = kNaN;  // the heading component the law uses
  double lateral_offset_m = kNaN;   // the lateral offset the law uses (NaN: none)
  double integral_correction_rad = 0.0;  // the integral term of the law (geometric, MNPC)
  double omega_radps = 0.0;
};

// Lateral offset from the two windows: the mean of (gl_n - gl_t) / gl_gain and (gr_t - gr_n) /
// gr_gain over the sides present in both map and scan with a gain > 0; NaN when neither is.
double lateral_offset(double gl_n_m, double gl_t_m, double gr_n_m, double gr_t_m,
                      double gl_gain = 1.0, double gr_gain = 1.0);
// The same from the evidence's two sides and their gains.
double lateral_offset(const Evidence& e);

// The shared control law:
//   omega = clamp(k_theta * (heading_error + clamp(-k_lat * lateral + i, +-max_lat)) + ff, +-max_omega)
// with the integral term i = clamp(-k_i * integral, +-max_i) (ControlOptions). A NaN heading
// error or lateral offset contributes nothing (the integral term still applies); ff is the
// path's turn rate (NavigatorInputs::path_turn_rate_radps). Slew limiting is applied once, to the
// command, by NavigationCore.
double control_law(double heading_error_rad, double lateral_offset_m, const ControlOptions& c,
                   double feedforward_radps = 0.0, double integral_correction_rad = 0.0);
// The integral term of the law for an integral of the lateral offset [m*m].
double integral_correction(double lateral_integral_m2, const ControlOptions& c);

// Eq. 1: e_o = theta_n - theta_t.
NavigatorOutput odometry_navigator(const NavigatorInputs& in, const ControlOptions& c);
// Eq. 2: e_l = (gl_n - gl_t, gr_t - gr_n, theta_n - theta_t).
NavigatorOutput geometric_navigator(const NavigatorInputs& in, const ControlOptions& c);
// Eq. 3: e_m = theta_y,n - theta_y,t.
NavigatorOutput magnetic_navigator(const NavigatorInputs& in, const ControlOptions& c);
// Eq. 4: e_c = (theta_y,n - theta_y,t, gl_n - gl_t, gr_t - gr_n).
NavigatorOutput mnpc_navigator(const NavigatorInputs& in, const ControlOptions& c);

}  // namespace magnav::nav
