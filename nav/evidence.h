#pragma once
// The evidence of one control cycle (method.md §5-6): what the map says at the localized node and
// what the sensors measured, each pair the paper compares (n: map, t: now). NavigationCore builds
// it once per step; the arbiter judges it (assess), the navigators steer by it (NavigatorInputs)
// and the telemetry reports it (Telemetry::evidence), all the same struct. Fixed size.
#include "nav/types.h"

namespace magnav::nav {

struct Evidence {
  // One lateral window (method.md §3): g at the node and in the last scan, and how the scan's
  // side was measured (LateralDistances::Side).
  struct Side {
    double g_n_m = kNaN;  // taught at the node; NaN = absent
    double g_t_m = kNaN;  // the last scan's, at the axle centre; NaN = absent or no scan yet
    // The turn the scan's window was measured with (route frame: theta_t - theta_n at that scan,
    // or 0 where the side fell back to the robot frame; 0 in the robot frame). NaN: no scan yet.
    double rotation_rad = kNaN;
    // How far back along the path it was laid (node frame: d_t - d_n, or 0 where the side fell
    // back to the robot frame; 0 in the robot and route frames). NaN: no scan yet.
    double shift_m = kNaN;
    // The front-edge gain (LateralDistances::Side::gain): the side's offset is its g difference
    // divided by it; 1 = the paper's, 0 = the side carries no offset. NaN: no scan yet (then
    // g_t_m is NaN too, and the side carries no offset either).
    double gain = kNaN;
  };

  // Odometric heading (eqs. 1-2): the node's theta_n and the localizer's theta_t [rad].
  double theta_n_rad = 0.0;
  double theta_t_rad = 0.0;
  // Magnetic azimuth (eqs. 3-4): the node's and the last magnetometer sample's [rad].
  double theta_y_n_rad = kNaN;
  double theta_y_t_rad = kNaN;
  // Vertical field (eq. 6): the node's and the last sample's [G].
  double bz_n_gauss = kNaN;
  double bz_t_gauss = kNaN;
  Side left;   // gl (eq. 5: |gl_n - gl_t|)
  Side right;  // gr (eq. 5: |gr_t - gr_n|)
  // Age of each sensor's last accepted sample at this cycle's stamp [s]; NaN = never received.
  double odometry_age_s = kNaN;
  double magnetometer_age_s = kNaN;
  double lidar_age_s = kNaN;
};

}  // namespace magnav::nav
