// The drive train: actuation latency, slew and velocity lag, wheel forces and traction slip,
// arc integration with the true geometry, collisions; the terrain attitude; encoder odometry.
#include <algorithm>
#include <cmath>

#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

// The robot stands on the ground at its four contact points: the wheels (the true track) and
// the front and back of its hull (casters).
void Simulator::Impl::update_attitude() {
  if (terrain.empty()) return;
  attitude = terrain.attitude(pose.x_m, pose.y_m, pose.theta_rad, sc->robot.length_m,
                              sc->robot.wheel_base_m * (1.0 + sc->robot.wheel_base_error));
}

void Simulator::Impl::slip_at(const Vec2& p, double* sl, double* sr) const {
  *sl = 0;
  *sr = 0;
  for (const SlipPatch& s : sc->robot.slip_patches) {
    if (point_in_polygon(p, s.polygon)) {
      *sl = s.left_slip;
      *sr = s.right_slip;
      return;
    }
  }
}

// One control period of physics: the command turned into wheel set-points, then `substeps`
// physics steps, then the collision check.
void Simulator::Impl::integrate(const nav::Command& cmd) {
  const RobotSpec& r = sc->robot;
  DriveStep d;
  d.h = period / substeps;
  const double h = d.h;
  const double v = std::isfinite(cmd.v_mps) ? cmd.v_mps : 0.0;
  const double w = std::isfinite(cmd.omega_radps) ? cmd.omega_radps : 0.0;
  // The motor controller converts (v, omega) with the nominal geometry.
  d.target_l = (v - 0.5 * w * r.wheel_base_m) / r.wheel_radius_m;
  d.target_r = (v + 0.5 * w * r.wheel_base_m) / r.wheel_radius_m;
  d.max_dw = r.max_accel_mps2 / r.wheel_radius_m * h;
  // Actuation: the set-point the wheels see now is the one sent command_latency_s ago (a FIFO
  // of one entry per physics step, at rest before the first command); the velocity loop
  // follows the slewed set-point with a first-order lag.
  d.delay_steps = static_cast<int>(std::lround(r.command_latency_s / h));
  d.lag = r.velocity_time_constant_s > 0 ? 1.0 - std::exp(-h / r.velocity_time_constant_s) : 1.0;
  if (static_cast<int>(command_fifo.size()) != d.delay_steps) command_fifo.assign(static_cast<std::size_t>(d.delay_steps), {0.0, 0.0});
  d.radius_l = r.wheel_radius_m * (1.0 + r.left_scale_error);
  d.radius_r = r.wheel_radius_m * (1.0 + r.right_scale_error);
  d.base = r.wheel_base_m * (1.0 + r.wheel_base_error);
  d.load = r.driven_wheel_load_share * r.mass_kg * kGravity;
  const nav::Pose2 before = pose;
  for (int k = 0; k < substeps; ++k) drive_substep(d);
  stop_on_collision(before);
}

// One physics step: the FIFO, the slew and the velocity lag; the drive force per wheel (half
// the robot's inertia times the wheel's acceleration plus rolling resistance on its half of
// the weight), which sets the motor current (magnetometer) and, through the tyre's slip
// stiffness, the traction slip (turning and accelerating wheels slip more); slip patches and
// travel noise; the arc with the true wheel base.
void Simulator::Impl::drive_substep(const DriveStep& d) {
  const RobotSpec& r = sc->robot;
  const double g = kGravity;
  const double h = d.h, target_l = d.target_l, target_r = d.target_r, max_dw = d.max_dw, lag = d.lag;
  const double radius_l = d.radius_l, radius_r = d.radius_r, base = d.base, load = d.load;
  const int delay_steps = d.delay_steps;
  const double old_l = wheel_rate_l, old_r = wheel_rate_r;
  double seen_l = target_l, seen_r = target_r;
  if (delay_steps > 0) {
    const std::size_t k_fifo = fifo_head;
    seen_l = command_fifo[k_fifo].first;
    seen_r = command_fifo[k_fifo].second;
    command_fifo[k_fifo] = {target_l, target_r};
    fifo_head = (k_fifo + 1) % command_fifo.size();
  }
  set_l += std::clamp(seen_l - set_l, -max_dw, max_dw);
  set_r += std::clamp(seen_r - set_r, -max_dw, max_dw);
  if (r.velocity_time_constant_s > 0) {
    wheel_rate_l += lag * (set_l - wheel_rate_l);
    wheel_rate_r += lag * (set_r - wheel_rate_r);
  } else {  // exactly the slewed set-point (the clean world's arithmetic, bit for bit)
    wheel_rate_l = set_l;
    wheel_rate_r = set_r;
  }
  auto force = [&](double before_rate, double rate, double radius) {
    const double a = (rate - before_rate) * radius / h;
    const double roll = rate > 0 ? 1.0 : rate < 0 ? -1.0 : 0.0;
    return 0.5 * r.mass_kg * (a + roll * r.rolling_resistance * g);
  };
  const double f_l = force(old_l, wheel_rate_l, radius_l);
  const double f_r = force(old_r, wheel_rate_r, radius_r);
  motor_current_l = f_l * radius_l / r.wheel_torque_nm_per_ampere;
  motor_current_r = f_r * radius_r / r.wheel_torque_nm_per_ampere;
  const double dphi_l = wheel_rate_l * h, dphi_r = wheel_rate_r * h;
  enc_angle_l += dphi_l;
  enc_angle_r += dphi_r;
  double sl = 0, sr = 0;
  if (!r.slip_patches.empty()) slip_at(Vec2(pose.x_m, pose.y_m), &sl, &sr);
  double dl = dphi_l * radius_l * (1.0 - sl);
  double dr = dphi_r * radius_r * (1.0 - sr);
  if (r.slip_stiffness > 0) {
    dl *= 1.0 - std::clamp(f_l / (r.slip_stiffness * load), -0.5, 0.5);
    dr *= 1.0 - std::clamp(f_r / (r.slip_stiffness * load), -0.5, 0.5);
  }
  if (r.wheel_noise_m_per_sqrt_m > 0) {
    dl += r.wheel_noise_m_per_sqrt_m * std::sqrt(std::abs(dl)) * rng_wheels.gaussian();
    dr += r.wheel_noise_m_per_sqrt_m * std::sqrt(std::abs(dr)) * rng_wheels.gaussian();
  }
  const double ds = 0.5 * (dl + dr);
  const double dth = (dr - dl) / base;
  const double mid = pose.theta_rad + 0.5 * dth;
  pose.x_m += ds * std::cos(mid);
  pose.y_m += ds * std::sin(mid);
  pose.theta_rad = wrap_angle(pose.theta_rad + dth);
  true_travel += std::abs(ds);
  body_v = ds / h;
  body_omega = dth / h;
}

// A robot that drives into something stops there (the wheels may still turn: they slip).
void Simulator::Impl::stop_on_collision(const nav::Pose2& before) {
  const RobotSpec& r = sc->robot;
  const Vec2 p(pose.x_m, pose.y_m);
  const double radius = 0.5 * r.width_m;
  bool hit = static_geometry.any_within(p, radius) ||
             (has_items(hedge_geometry) && hedge_geometry.any_within(p, radius)) ||
             (has_items(glass_geometry) && glass_geometry.any_within(p, radius)) ||
             (has_items(dark_geometry) && dark_geometry.any_within(p, radius));
  for (const VehicleState& veh : vehicles) {
    if (veh.present && point_box_distance(p, veh.box) < radius) hit = true;
  }
  if (hit) {
    collided = true;
    pose = before;
  }
}

void Simulator::Impl::sample_odometry() {
  const RobotSpec& r = sc->robot;
  const double per_tick = 2.0 * M_PI / r.encoder_ticks_per_rev;
  const auto tl = static_cast<std::int64_t>(std::floor(enc_angle_l / per_tick));
  const auto tr = static_cast<std::int64_t>(std::floor(enc_angle_r / per_tick));
  const double m_per_tick = per_tick * r.wheel_radius_m;  // nominal calibration
  odo.stamp_s = t;
  odo.delta_left_m = static_cast<double>(tl - ticks_l) * m_per_tick;
  odo.delta_right_m = static_cast<double>(tr - ticks_r) * m_per_tick;
  ticks_l = tl;
  ticks_r = tr;
}

}  // namespace magnav::sim
