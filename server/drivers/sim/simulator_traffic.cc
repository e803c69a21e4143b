// The moving things of the world: vehicles (box, path, dipoles) and pedestrians (groups,
// behaviours, triggers, stepping aside).
#include <algorithm>
#include <cmath>

#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

void Simulator::Impl::update_vehicles() {
  const Vec3 earth_dir = sc->earth_field_gauss.normalized();
  for (VehicleState& v : vehicles) {
    const Vehicle& s = *v.spec;
    v.box = s.pose;
    v.present = true;
    if (!s.path.empty()) {
      if (t < s.start_s) {
        v.present = false;
      } else {
        PathLine line(s.path);
        const double travel = std::min(line.length(), (t - s.start_s) * s.speed_mps);
        v.box.center = line.point(travel);
        v.box.heading_rad = line.heading(travel);
      }
    }
    v.dipoles.clear();
    if (!v.present) continue;
    const double c = std::cos(v.box.heading_rad), sn = std::sin(v.box.heading_rad);
    const int n = s.dipole_count;
    for (int k = 0; k < n; ++k) {
      const double along = n == 1 ? 0.0 : (-0.5 + (k + 0.5) / n) * s.pose.length_m;
      Dipole d;
      d.position_m = Vec3(v.box.center.x() + c * along, v.box.center.y() + sn * along, s.dipole_height_m);
      const Vec3& pb = s.permanent_moment_am2;
      const Vec3 perm(c * pb.x() - sn * pb.y(), sn * pb.x() + c * pb.y(), pb.z());
      d.moment_am2 = (s.induced_moment_am2 * earth_dir + perm) / n;
      v.dipoles.push_back(d);
    }
  }
}

void Simulator::Impl::update_pedestrians(double dt) {
  const Vec2 rp(pose.x_m, pose.y_m);
  const Vec2 rfwd(std::cos(pose.theta_rad), std::sin(pose.theta_rad));
  const Vec2 rleft(-rfwd.y(), rfwd.x());
  for (Pedestrian& p : peds) {
    if (p.gone) continue;
    const PedestrianGroup& g = sc->pedestrians[static_cast<std::size_t>(p.group)];
    if (!p.active) {
      const bool trig = g.start_time_s >= 0 ? t >= g.start_time_s
                                            : robot_along_desired >= g.trigger_along_m;
      if (!trig) continue;
      p.active = true;
      p.robot_travel_at_start = true_travel;
      p.pos = nominal(p, g, rp, rfwd, rleft);
      continue;
    }
    const double sway = g.jitter_m * 0.3 * std::sin(0.8 * t + p.sway_phase);
    Vec2 target = p.pos;
    double max_speed = g.speed_mps * p.speed_factor;
    if (!p.finished) {
      switch (g.behaviour) {
        case Behaviour::kWalkPast:
        case Behaviour::kCross:
          p.progress_m += g.speed_mps * p.speed_factor * dt;
          if (p.progress_m >= g.distance_m) p.finished = true;
          target = nominal(p, g, rp, rfwd, rleft) + sway * path_normal(p, g);
          max_speed *= 1.5;  // catch up after stepping aside
          break;
        case Behaviour::kFollow:
        case Behaviour::kAlongside:
          if (true_travel - p.robot_travel_at_start >= g.distance_m) {
            p.finished = true;
          } else {
            target = nominal(p, g, rp, rfwd, rleft) + sway * rleft;
            max_speed = 2.0;  // they keep up with the robot
          }
          break;
      }
    }
    const Vec2 step = target - p.pos;
    const double len = step.norm();
    const double max_step = max_speed * dt;
    p.pos += len > max_step ? Vec2(step * (max_step / len)) : step;
    // People step aside rather than walk into the robot.
    const double keep = 0.5 * std::hypot(sc->robot.length_m, sc->robot.width_m) + g.radius_m + 0.1;
    const Vec2 away = p.pos - rp;
    const double dist = away.norm();
    if (dist < keep) p.pos = rp + (dist > 1e-6 ? Vec2(away / dist) : rleft) * keep;
    if (p.finished && dist > 25.0) p.gone = true;
  }
}

Vec2 Simulator::Impl::path_normal(const Pedestrian& p, const PedestrianGroup& g) const {
  return desired.left_normal(g.at_along_m + (g.behaviour == Behaviour::kWalkPast ? walk_s(p, g) - g.at_along_m : 0));
}

double Simulator::Impl::walk_s(const Pedestrian& p, const PedestrianGroup& g) const {
  const double start = g.at_along_m + (g.oncoming ? 1 : -1) * p.member * g.spacing_m;
  return start + (g.oncoming ? -1 : 1) * p.progress_m;
}

Vec2 Simulator::Impl::nominal(const Pedestrian& p, const PedestrianGroup& g, const Vec2& rp, const Vec2& rfwd,
             const Vec2& rleft) const {
  switch (g.behaviour) {
    case Behaviour::kWalkPast: {
      const double s = walk_s(p, g);
      return desired.point(s) + (g.lateral_m + p.lateral_jitter_m) * desired.left_normal(s);
    }
    case Behaviour::kCross: {
      // Members cross side by side, staggered along the path and in time.
      const double s = g.at_along_m + p.member * 0.6 * g.spacing_m * (p.member % 2 ? 1 : -1) * 0.5 +
                       p.lateral_jitter_m;
      const double side = g.lateral_m >= 0 ? 1.0 : -1.0;
      const double lat = g.lateral_m + side * p.member * g.spacing_m - side * p.progress_m;
      return desired.point(s) + lat * desired.left_normal(s);
    }
    case Behaviour::kFollow:
      return rp - (g.gap_m + p.member * g.spacing_m) * rfwd +
             (g.lateral_m + p.lateral_jitter_m) * rleft;
    case Behaviour::kAlongside:
      return rp + (g.gap_m - p.member * g.spacing_m) * rfwd +
             (g.lateral_m + p.lateral_jitter_m) * rleft;
  }
  return rp;
}

}  // namespace magnav::sim
