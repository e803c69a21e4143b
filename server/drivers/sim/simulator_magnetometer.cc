// The magnetometer: the true field at the sensor (earth, dipoles, vehicles), tilt, heading
// drift and the robot's own disturbances.
#include <cmath>

#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

Vec3 Simulator::Impl::field_at(const Vec3& p) const {
  Vec3 b = earth_gauss + static_field.field_gauss(p);
  for (const VehicleState& v : vehicles) {
    for (const Dipole& d : v.dipoles) b += dipole_field_gauss(d.moment_am2, p - d.position_m);
  }
  return b;
}

void Simulator::Impl::sample_magnetometer() {
  const MagnetometerSpec& m = sc->magnetometer;
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  const Vec3 p(pose.x_m + c * m.forward_offset_m, pose.y_m + s * m.forward_offset_m, m.height_m);
  const Vec3 b = field_at(p);
  // In the sensor frame the horizontal field points at phi = psi - theta; the compass reports
  // the heading counter-clockwise, corrected for the nominal declination.
  const double bx_body = c * b.x() + s * b.y();
  const double by_body = -s * b.x() + c * b.y();
  double phi = std::atan2(by_body, bx_body);
  double bz_sensor = b.z();
  if (m.tilt_effects) tilted_magnetometer(Vec3(bx_body, by_body, b.z()), &phi, &bz_sensor);
  if (m.heading_drift_sigma_rad > 0) {
    const double a = std::exp(-(t - last_mag_t) / m.heading_drift_time_constant_s);
    heading_drift = a * heading_drift +
                    m.heading_drift_sigma_rad * std::sqrt(1 - a * a) * rng_mag.gaussian();
  }
  last_mag_t = t;
  mag.stamp_s = t;
  // The robot's own disturbances: the motor currents (their residual cable loops) and the
  // temperature drift of the bz offset.
  double own = 0;
  if (m.motor_coupling_gauss_per_ampere > 0)
    own += m.motor_coupling_gauss_per_ampere * (motor_current_l + motor_current_r);
  if (m.bz_temperature_coefficient_gauss_per_kelvin != 0) {
    const double warm = m.self_heating_kelvin * (1.0 - std::exp(-t / m.self_heating_time_constant_s));
    own += m.bz_temperature_coefficient_gauss_per_kelvin * (run_temperature_k + warm);
  }
  mag.bz_gauss = bz_sensor + own + m.bz_bias_gauss + m.bz_noise_gauss * rng_mag.gaussian();
  mag.theta_y_rad = wrap_angle(earth_azimuth - phi + m.heading_bias_rad + heading_drift +
                               m.heading_noise_rad * rng_mag.gaussian());
}

// The field `level` (yaw-aligned, level frame: x forward, y left, z up) as a sensor tilted by
// the robot's pitch (nose up) and roll (left up) reads it, levelled again with the
// accelerometer's tilt estimate for the azimuth: phi of the levelled field; bz the sensor's
// own z (or the levelled z).
void Simulator::Impl::tilted_magnetometer(const Vec3& level, double* phi, double* bz) {
  const MagnetometerSpec& m = sc->magnetometer;
  const double g = 9.80665;
  // Accelerometer: gravity's reaction plus the acceleration (forward; centripetal to the
  // left), read as tilt; first-order filter.
  const double raw_pitch = attitude.pitch_rad + accel_fwd / g;
  const double raw_roll = attitude.roll_rad + body_v * body_omega / g;
  if (!tilt_est_init) {  // switched on at rest: the static tilt
    tilt_est_pitch = attitude.pitch_rad;
    tilt_est_roll = attitude.roll_rad;
    last_tilt_t = t;
    tilt_est_init = true;
  }
  const double dt = t - last_tilt_t;
  const double k = m.tilt_filter_time_constant_s > 0 ? 1.0 - std::exp(-dt / m.tilt_filter_time_constant_s) : 1.0;
  tilt_est_pitch += k * (raw_pitch - tilt_est_pitch);
  tilt_est_roll += k * (raw_roll - tilt_est_roll);
  last_tilt_t = t;
  const Vec3 sensor = level_to_body(level, attitude.pitch_rad, attitude.roll_rad);
  const Vec3 levelled = body_to_level(sensor, tilt_est_pitch, tilt_est_roll);
  *phi = std::atan2(levelled.y(), levelled.x());
  *bz = m.bz_tilt_compensated ? levelled.z() : sensor.z();
}

}  // namespace magnav::sim
