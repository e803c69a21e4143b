#pragma once
// From a MicroStrain's accelerometer and magnetometer to what the navigation core reads
// (nav::MagnetometerSample): bz, the vertical field component (up positive, as the simulator's
// world z), and theta_y, the magnetic azimuth counter-clockwise. Pure.
//
// Device frame: x forward, y right, z down (MicroStrain's, label up), mounted with x along the
// robot's forward axis. At rest the accelerometer reads the specific force f = -g, which points
// up: u = f / |f|. Then
//   bz      = m . u                                   (tilt-compensated vertical component)
//   m_h     = m - (m . u) u                           (horizontal field)
//   f_h     = x - (x . u) u, normalised               (forward, horizontal)
//   r_h     = (-u) x f_h                              (right, horizontal)
//   theta_y = atan2(m_h . r_h, m_h . f_h)
// Level, that is atan2(m_y, m_x): the robot's heading from magnetic north, counter-clockwise
// (the field, fixed in the world, turns clockwise in the device as the robot turns left).
// While the robot accelerates, f is not -g; |f| outside 1 +- max_accel_deviation_g is refused.
#include <array>
#include <string>

namespace magnav::drivers::microstrain {

struct HeadingOptions {
  double max_accel_deviation_g = 0.15;  // |f| must lie in [1 - d, 1 + d] g to be taken as gravity
  bool level_without_accel = false;     // no accelerometer: assume level (bz = -m_z)
};

struct MagHeading {
  double bz_gauss = 0;
  double theta_y_rad = 0;
  double tilt_rad = 0;  // angle between the device's -z and up
};

bool mag_heading(const std::array<double, 3>* accel_g, const std::array<double, 3>& mag_gauss,
                 const HeadingOptions& o, MagHeading* out, std::string* error);

}  // namespace magnav::drivers::microstrain
