#include "server/drivers/sim/simulator.h"

#include <cmath>
#include <cstdio>
#include <utility>

#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

// --- path tracking ------------------------------------------------------------------------
PathLine::Projection track(const PathLine& line, const Vec2& p, PathTrack* state) {
  PathLine::Projection pr;
  if (!state->tracked) {
    pr = line.project(p);
    state->tracked = true;
  } else {
    const std::size_t first = state->segment > 20 ? state->segment - 20 : 0;
    pr = line.project(p, first, state->segment + 40, state->s - kTrackWindowMeters,
                      state->s + kTrackWindowMeters);
  }
  state->segment = pr.segment;
  state->s = pr.s;
  return pr;
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

Simulator::Impl::Impl(std::shared_ptr<const Scenario> s, const SimOptions& o)
    : sc(std::move(s)), opt(o), rng_wheels(o.seed, stream_id("wheels")),
      rng_mag(o.seed, stream_id("magnetometer")), rng_lidar(o.seed, stream_id("lidar")),
      rng_peds(o.seed, stream_id("pedestrians")), rng_surface(o.seed, stream_id("lidar surfaces")) {
  day = sc->find_day(opt.day);
  if (!day) {
    throw ScenarioError(sc->source + ": days: day " + std::to_string(opt.day) +
                        " is not listed in the scenario");
  }
  if (!(opt.control_rate_hz > 0 && opt.control_rate_hz <= 1000)) {
    throw ScenarioError("SimOptions.control_rate_hz must be in (0, 1000]");
  }
  period = 1.0 / opt.control_rate_hz;
  substeps = std::max(1, static_cast<int>(std::ceil(sc->robot.physics_rate_hz * period - 1e-9)));
  desired = PathLine(sc->desired_path);
  earth_gauss = sc->earth_field_gauss + day->earth_field_offset_gauss;
  earth_azimuth = std::atan2(sc->earth_field_gauss.y(), sc->earth_field_gauss.x());
  build_geometry();
  terrain = Terrain(sc->terrain);
  std::vector<Dipole> dipoles = sc->manholes;
  for (const auto& a : sc->disturbed_areas) dipoles.insert(dipoles.end(), a.dipoles.begin(), a.dipoles.end());
  for (const auto& g : sc->bicycle_groups) {
    for (const Dipole& d : bicycle_dipoles(g, opt.day, sc->earth_field_gauss)) dipoles.push_back(d);
  }
  {
    Rng temperature(o.seed, stream_id("magnetometer temperature"));
    run_temperature_k = sc->magnetometer.ambient_temperature_sigma_kelvin * temperature.gaussian();
  }
  static_field = DipoleField(std::move(dipoles));
  for (const Vehicle& v : sc->vehicles) {
    if (!on_day(v.days, opt.day)) continue;
    VehicleState st;
    st.spec = &v;
    vehicles.push_back(st);
  }
  for (std::size_t g = 0; g < sc->pedestrians.size(); ++g) {
    const PedestrianGroup& pg = sc->pedestrians[g];
    if (!on_day(pg.days, opt.day)) continue;
    Rng member_rng(pg.seed ^ opt.seed, stream_id(pg.name));
    for (int k = 0; k < pg.count; ++k) {
      Pedestrian p;
      p.group = static_cast<int>(g);
      p.member = k;
      p.lateral_jitter_m = pg.jitter_m * member_rng.uniform(-1, 1);
      p.speed_factor = 1.0 + 0.1 * member_rng.uniform(-1, 1);
      p.sway_phase = member_rng.uniform(0, 2 * M_PI);
      peds.push_back(p);
    }
  }
  // LIDAR geometry.
  const LidarSpec& L = sc->lidar;
  scan.angle_min_rad = -0.5 * L.fov_rad;
  scan.angle_increment_rad = L.fov_rad / (L.beams - 1);
  scan.range_min_m = L.range_min_m;
  scan.range_max_m = L.range_max_m;
  scan.ranges_m.assign(static_cast<std::size_t>(L.beams), 0.0f);
  scan.valid.assign(static_cast<std::size_t>(L.beams), 0);
  beam_cos.resize(static_cast<std::size_t>(L.beams));
  beam_sin.resize(static_cast<std::size_t>(L.beams));
  beam_usable.resize(static_cast<std::size_t>(L.beams));
  for (int i = 0; i < L.beams; ++i) {
    const double a = scan.angle_min_rad + i * scan.angle_increment_rad;
    beam_cos[static_cast<std::size_t>(i)] = std::cos(a);
    beam_sin[static_cast<std::size_t>(i)] = std::sin(a);
    beam_usable[static_cast<std::size_t>(i)] = std::abs(a) <= 0.5 * L.usable_fov_rad + 1e-9;
    if (beam_usable[static_cast<std::size_t>(i)]) {
      if (last_usable < first_usable) first_usable = i;
      last_usable = i;
    }
  }
  heading_drift = sc->magnetometer.heading_drift_sigma_rad * rng_mag.gaussian();
  pose = start_pose();
  update_attitude();
  update_vehicles();
  fill_truth();
}

nav::Pose2 Simulator::Impl::start_pose() const {
  nav::Pose2 p;
  p.x_m = sc->desired_path[0].x();
  p.y_m = sc->desired_path[0].y();
  p.theta_rad = desired.heading(0.0);
  return p;
}

void Simulator::Impl::fill_truth() {
  truth.stamp_s = t;
  truth.pose = pose;
  truth.collided = collided;
  const Vec2 rp(pose.x_m, pose.y_m);
  const auto pr = track(desired, rp, &desired_track);
  robot_along_desired = pr.s;
  if (reference.segment_count() > 0) {
    const auto rr = track(reference, rp, &ref_track);
    truth.lateral_error_m = rr.lateral;
    truth.along_m = rr.s;
  } else {
    truth.lateral_error_m = pr.lateral;
    truth.along_m = pr.s;
  }
  Box hull;
  hull.center = rp;
  hull.heading_rad = pose.theta_rad;
  hull.length_m = sc->robot.length_m;
  hull.width_m = sc->robot.width_m;
  truth.min_clearance_m = nav::kNaN;
  truth.objects.clear();
  for (const Pedestrian& p : peds) {
    if (!p.active || p.gone) continue;
    const double r = sc->pedestrians[static_cast<std::size_t>(p.group)].radius_m;
    drivers::TruthObject o;
    o.kind = "pedestrian";
    o.x_m = p.pos.x();
    o.y_m = p.pos.y();
    o.radius_m = r;
    truth.objects.push_back(o);
    const double clearance = point_box_distance(p.pos, hull);
    if (!(clearance >= truth.min_clearance_m)) truth.min_clearance_m = clearance;
  }
  for (const VehicleState& v : vehicles) {
    if (!v.present) continue;
    drivers::TruthObject o;
    o.kind = "vehicle";
    o.x_m = v.box.center.x();
    o.y_m = v.box.center.y();
    o.heading_rad = v.box.heading_rad;
    o.length_m = v.box.length_m;
    o.width_m = v.box.width_m;
    o.radius_m = 0.5 * std::hypot(v.box.length_m, v.box.width_m);
    truth.objects.push_back(o);
  }
}

bool Simulator::Impl::silenced(SensorOutage::Sensor sensor) const {
  for (const auto& o : sc->sensor_outages)
    if (o.sensor == sensor && t >= o.from_s && t < o.to_s && on_day(o.days, opt.day)) return true;
  return false;
}

bool Simulator::Impl::cycle(const nav::Command& cmd, nav::SensorFrame* frame) {
  integrate(cmd);
  update_attitude();
  accel_fwd = (body_v - last_cycle_v) / period;
  last_cycle_v = body_v;
  t += period;
  update_vehicles();
  update_pedestrians(period);
  fill_truth();
  *frame = nav::SensorFrame{};
  frame->stamp_s = t;
  sample_odometry();
  if (!silenced(SensorOutage::Sensor::kOdometry)) frame->odometry = &odo;
  if (t + 1e-9 >= next_mag_t) {
    sample_magnetometer();
    if (!silenced(SensorOutage::Sensor::kMagnetometer)) frame->magnetometer = &mag;
    next_mag_t += 1.0 / sc->magnetometer.rate_hz;
    if (next_mag_t < t) next_mag_t = t + 1.0 / sc->magnetometer.rate_hz;
  }
  if (t + 1e-9 >= next_scan_t) {
    sample_scan();
    if (!silenced(SensorOutage::Sensor::kLidar)) frame->scan = &scan;
    next_scan_t += 1.0 / sc->lidar.rate_hz;
    if (next_scan_t < t) next_scan_t = t + 1.0 / sc->lidar.rate_hz;
  }
  return true;
}

Simulator::Simulator(std::shared_ptr<const Scenario> scenario, const SimOptions& options)
    : impl_(std::make_unique<Impl>(std::move(scenario), options)) {}
Simulator::~Simulator() = default;

bool Simulator::cycle(const nav::Command& cmd, nav::SensorFrame* frame) { return impl_->cycle(cmd, frame); }
double Simulator::time_s() const { return impl_->t; }
double Simulator::period_s() const { return impl_->period; }
std::optional<drivers::GroundTruth> Simulator::truth() const { return impl_->truth; }

void Simulator::set_reference_trajectory(std::vector<nav::Pose2> true_poses) {
  std::vector<Vec2> pts;
  for (const auto& p : true_poses) {
    const Vec2 q(p.x_m, p.y_m);
    if (pts.empty() || (q - pts.back()).norm() > 1e-3) pts.push_back(q);
  }
  impl_->reference = pts.size() >= 2 ? PathLine(std::move(pts)) : PathLine();
  impl_->ref_track = {};
  impl_->fill_truth();
}

void Simulator::reset_pose(const nav::Pose2& true_pose) {
  impl_->pose = true_pose;
  impl_->wheel_rate_l = impl_->wheel_rate_r = 0;
  impl_->set_l = impl_->set_r = 0;
  impl_->command_fifo.clear();  // placed at rest: nothing in transit
  impl_->fifo_head = 0;
  impl_->update_attitude();
  impl_->tilt_est_init = false;  // placed at rest: the accelerometer starts from the true tilt
  impl_->desired_track = {};
  impl_->ref_track = {};
  impl_->fill_truth();
}

nav::Pose2 Simulator::start_pose() const { return impl_->start_pose(); }
const Scenario& Simulator::scenario() const { return *impl_->sc; }

WorldDrawing Simulator::drawing() const {
  WorldDrawing w;
  const Scenario& s = *impl_->sc;
  auto poly = [](const std::vector<Vec2>& pts, bool closed) {
    std::vector<std::pair<double, double>> out;
    for (const Vec2& p : pts) out.emplace_back(p.x(), p.y());
    if (closed && !pts.empty()) out.emplace_back(pts[0].x(), pts[0].y());
    return out;
  };
  for (const auto& wl : s.walls) w.polylines.push_back(poly(wl, false));
  for (const auto& b : s.buildings) w.polylines.push_back(poly(b, true));
  for (const Box& b : impl_->bicycles) {
    const auto c = box_corners(b);
    w.polylines.push_back(poly({c[0], c[1], c[2], c[3]}, true));
  }
  for (const auto& c : s.circles) w.circles.push_back({c.center.x(), c.center.y(), c.radius_m});
  for (const auto& m : s.manholes) w.manholes.push_back({m.position_m.x(), m.position_m.y()});
  for (const auto& a : s.disturbed_areas) w.disturbed_areas.push_back(poly(a.polygon, true));
  w.desired_path = poly(s.desired_path, false);
  return w;
}

int Simulator::day() const { return impl_->opt.day; }

std::array<double, 3> Simulator::field_gauss(double x_m, double y_m, double z_m) const {
  const Vec3 b = impl_->field_at(Vec3(x_m, y_m, z_m));
  return {b.x(), b.y(), b.z()};
}

ScenarioInfo scenario_info(const Scenario& s) {
  ScenarioInfo info;
  info.name = s.name;
  info.description = s.description;
  info.source = s.source;
  info.teach_day = s.teach_day;
  info.repeat_day = s.repeat_day;
  for (const auto& d : s.days) info.days.push_back(d.day);
  info.desired_path_length_m = PathLine(s.desired_path).length();
  info.wheel_base_meters = s.robot.wheel_base_m;
  info.lidar_forward_offset_meters = s.lidar.forward_offset_m;
  info.lidar_beams = s.lidar.beams;
  info.lidar_fov_rad = s.lidar.fov_rad;
  info.lidar_usable_fov_rad = s.lidar.usable_fov_rad;
  info.lidar_range_max_m = s.lidar.range_max_m;
  info.speed_mps = s.robot.speed_mps;
  return info;
}

std::optional<std::string> check_against_nav(const ScenarioInfo& sc, const nav::NavOptions& nav) {
  if (std::abs(nav.wheel_base_meters - sc.wheel_base_meters) > 1e-9) {
    return "nav.wheel_base_meters (" + fixed(nav.wheel_base_meters, 3) +
           ") differs from the scenario's robot.wheel_base_meters (" + fixed(sc.wheel_base_meters, 3) +
           "): odometry would turn the wrong amount";
  }
  if (std::abs(nav.lidar_forward_offset_meters - sc.lidar_forward_offset_meters) > 1e-9) {
    return "nav.lidar_forward_offset_meters (" + fixed(nav.lidar_forward_offset_meters, 3) +
           ") differs from the scenario's sensors.lidar.forward_offset_meters (" +
           fixed(sc.lidar_forward_offset_meters, 3) + ")";
  }
  if (nav.expected_beam_count > 0 && sc.lidar_beams != nav.expected_beam_count) {
    return "the scenario's sensors.lidar.beams (" + std::to_string(sc.lidar_beams) +
           ") differs from nav.expected_beam_count (" + std::to_string(nav.expected_beam_count) +
           "): the core would refuse every scan";
  }
  // The beams seen are those of the field of view that the armour does not mask; one beam of
  // slack at the +-90 deg edge (as the replay's window check).
  const double seen = std::min(sc.lidar_fov_rad, sc.lidar_usable_fov_rad);
  const double increment =
      sc.lidar_beams > 1 ? sc.lidar_fov_rad / static_cast<double>(sc.lidar_beams - 1) : 0.0;
  if (0.5 * seen + increment < 0.5 * M_PI) {
    return "the scenario's LIDAR sees +-" + fixed(0.5 * seen * 180.0 / M_PI, 1) +
           " deg (sensors.lidar.fov_degrees " + fixed(sc.lidar_fov_rad * 180.0 / M_PI, 1) +
           ", usable_fov_degrees " + fixed(sc.lidar_usable_fov_rad * 180.0 / M_PI, 1) +
           "): not the side windows at +-90 deg (nav.lateral_window), so the geometric "
           "navigator and MNPC would never see g";
  }
  if (sc.lidar_range_max_m < nav.lateral.range_meters) {
    return "the scenario's sensors.lidar.range_max_meters (" + fixed(sc.lidar_range_max_m, 2) +
           ") is shorter than nav.lateral_window.range_meters (" +
           fixed(nav.lateral.range_meters, 2) + ")";
  }
  return std::nullopt;
}
}  // namespace magnav::sim
