// The teach run: the TeachDriver (a careful human operator on ground truth) and run_teach
// (the TeachDriver drives the simulator, nav::SensorTeacher records).
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "nav/teach_recorder.h"
#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

struct TeachDriver::Impl {
  std::shared_ptr<const Scenario> sc;
  PathLine path;
  PathTrack track;
  bool done = false;
  double phase1 = 0, phase2 = 0;
  double v_prev = 0;
  double lookahead_m = 1.2;
  double wobble_m = 0.04;
  double progress_m = 0.0;
  bool waiting = false;          // something is in the way (below: the first of them)
  drivers::TruthObject blocker;
  double waiting_since_s = 0.0;
};

namespace {

// Whether the robot-frame corridor 0 <= x <= length, |y| <= half_width overlaps a box with
// centre (cx, cy) and heading h in the robot frame and half extents a (along h) and b
// (separating axes: the corridor's two and the box's two).
bool corridor_meets_box(double length, double half_width, double cx, double cy, double h, double a,
                        double b) {
  const double c = std::abs(std::cos(h)), sn = std::abs(std::sin(h));
  const double hx = 0.5 * length, dx = cx - hx, dy = cy;
  if (std::abs(dx) > hx + c * a + sn * b) return false;
  if (std::abs(dy) > half_width + sn * a + c * b) return false;
  const double ch = std::cos(h), sh = std::sin(h);
  if (std::abs(dx * ch + dy * sh) > a + hx * c + half_width * sn) return false;
  if (std::abs(-dx * sh + dy * ch) > b + hx * sn + half_width * c) return false;
  return true;
}

}  // namespace

TeachDriver::TeachDriver(std::shared_ptr<const Scenario> scenario, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  impl_->sc = std::move(scenario);
  impl_->path = PathLine(impl_->sc->desired_path);
  Rng rng(seed, stream_id("teach_driver"));
  impl_->phase1 = rng.uniform(0, 2 * M_PI);
  impl_->phase2 = rng.uniform(0, 2 * M_PI);
}
TeachDriver::~TeachDriver() = default;

bool TeachDriver::done() const { return impl_->done; }
double TeachDriver::progress_m() const { return impl_->progress_m; }
std::string TeachDriver::waiting_for() const {
  const Impl& m = *impl_;
  if (!m.waiting) return {};
  return "a " + m.blocker.kind + " at (" + fixed(m.blocker.x_m, 1) + ", " + fixed(m.blocker.y_m, 1) +
         ") in the way since t = " + fixed(m.waiting_since_s, 1) + " s";
}

nav::Command TeachDriver::command(const drivers::GroundTruth& truth) {
  Impl& m = *impl_;
  const Vec2 p(truth.pose.x_m, truth.pose.y_m);
  const auto pr = track(m.path, p, &m.track);
  const double len = m.path.length();
  m.progress_m = pr.s;
  if (pr.s >= len - 0.02) m.done = true;
  if (m.done) return {};
  // A careful operator: a small slow wobble of the aim point, as a human hand does.
  const double s_aim = pr.s + m.lookahead_m;
  const double wob = m.wobble_m * (0.6 * std::sin(2 * M_PI * s_aim / 17.0 + m.phase1) +
                                   0.4 * std::sin(2 * M_PI * s_aim / 41.0 + m.phase2));
  const Vec2 aim = m.path.point(std::min(s_aim, len + m.lookahead_m)) + wob * m.path.left_normal(s_aim);
  const Vec2 d = aim - p;
  const double c = std::cos(truth.pose.theta_rad), sn = std::sin(truth.pose.theta_rad);
  const double xr = c * d.x() + sn * d.y();
  const double yr = -sn * d.x() + c * d.y();
  const double l2 = std::max(xr * xr + yr * yr, 1e-6);
  const double curvature = 2.0 * yr / l2;
  double v = m.sc->robot.speed_mps;
  // Slow down in sharp turns and at the end, wait for people in front.
  v = std::min(v, std::max(0.15, 0.8 / (std::abs(curvature) + 1e-6)));
  v = std::min(v, std::max(0.1, len - pr.s));
  // The way ahead: 1.5 m in front of the axle, the robot's width plus 0.2 m on each side.
  // People are circles; vehicles are their boxes (a car parked beside the path is not in the
  // way, however long it is).
  const double corridor_half_width = 0.5 * m.sc->robot.width_m + 0.2;
  const drivers::TruthObject* blocker = nullptr;
  for (const auto& o : truth.objects) {
    const double ox = c * (o.x_m - p.x()) + sn * (o.y_m - p.y());
    const double oy = -sn * (o.x_m - p.x()) + c * (o.y_m - p.y());
    const bool in_way =
        o.length_m > 0.0 && o.width_m > 0.0
            ? corridor_meets_box(1.5, corridor_half_width, ox, oy, o.heading_rad - truth.pose.theta_rad,
                                 0.5 * o.length_m, 0.5 * o.width_m)
            : ox > 0 && ox < 1.5 + o.radius_m && std::abs(oy) < corridor_half_width + o.radius_m;
    if (in_way) {
      v = 0;
      if (blocker == nullptr) blocker = &o;
    }
  }
  if (blocker != nullptr) {
    if (!m.waiting) m.waiting_since_s = truth.stamp_s;
    m.blocker = *blocker;
  }
  m.waiting = blocker != nullptr;
  nav::Command cmd;
  cmd.v_mps = v;
  cmd.omega_radps = std::clamp(v * curvature, -0.8, 0.8);
  if (v == 0 && std::abs(yr) > 0.0) cmd.omega_radps = 0;
  return cmd;
}
TeachResult run_teach(std::shared_ptr<const Scenario> scenario, const nav::NavOptions& nav_options,
                      std::uint64_t seed, double max_duration_s) {
  TeachResult result;
  if (auto err = check_against_nav(scenario_info(*scenario), nav_options)) {
    result.error = *err;
    return result;
  }
  SimOptions so;
  so.day = scenario->teach_day;
  so.seed = seed;
  Simulator sim(scenario, so);
  sim.reset_pose(sim.start_pose());
  TeachDriver driver(scenario, seed);
  nav::SensorTeacher teacher(nav_options);
  nav::SensorFrame frame;
  const double inf = std::numeric_limits<double>::infinity();
  Vec2 last(inf, inf);
  while (!driver.done()) {
    if (sim.time_s() > max_duration_s) {
      result.error = "teach run did not reach the end of the desired path within " +
                     fixed(max_duration_s, 0) + " s (at " + fixed(driver.progress_m(), 1) + " of " +
                     fixed(PathLine(scenario->desired_path).length(), 1) + " m" +
                     (driver.waiting_for().empty() ? std::string(")")
                                                   : "; waiting for " + driver.waiting_for() + ")");
      break;
    }
    const drivers::GroundTruth truth = *sim.truth();
    const Vec2 p(truth.pose.x_m, truth.pose.y_m);
    if ((p - last).norm() >= 0.05) {
      result.true_trajectory.push_back(truth.pose);
      last = p;
    }
    const nav::Command cmd = driver.command(truth);
    sim.cycle(cmd, &frame);
    if (sim.truth()->collided) {
      // The wheels would slip on and the recorder count travel that never happened.
      const nav::Pose2 at = sim.truth()->pose;
      result.error = "teach run: the robot hit something at (" + fixed(at.x_m, 2) + ", " +
                     fixed(at.y_m, 2) + "), " + fixed(driver.progress_m(), 1) +
                     " m along the desired path: it passes through or too close to the world's "
                     "geometry or a vehicle (robot half width " +
                     fixed(0.5 * scenario->robot.width_m, 2) + " m)";
      break;
    }
    if (auto err = teacher.step(frame)) {
      result.error = "teach recorder: " + *err;
      break;
    }
  }
  result.true_trajectory.push_back(sim.truth()->pose);
  result.duration_s = sim.time_s();
  result.map = teacher.finish();
  if (result.error.empty()) {
    if (auto err = result.map.validate()) result.error = "taught map invalid: " + *err;
  }
  return result;
}

}  // namespace magnav::sim
