#include "server/drivers/sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "server/drivers/sim/geometry.h"
#include "server/drivers/sim/json_reader.h"
#include "server/drivers/sim/rng.h"
#include "server/drivers/sim/scenario_fields.h"

namespace magnav::sim {

using json::Reader;

namespace {
constexpr double kBig = 1e6;  // coordinate bound [m]
}  // namespace

Vec2 to_vec(const std::pair<double, double>& p) { return Vec2(p.first, p.second); }

std::vector<Vec2> read_points(Reader& r, const char* key, std::size_t min_count) {
  std::vector<Vec2> out;
  for (const auto& p : r.points(key, min_count)) {
    if (std::abs(p.first) > kBig || std::abs(p.second) > kBig) r.fail(key, "coordinate beyond 1e6 m");
    out.push_back(to_vec(p));
  }
  return out;
}

std::vector<int> read_days(Reader& r) {
  std::vector<int> out;
  for (auto d : r.integers_or("days", {}, 0, 100000)) out.push_back(static_cast<int>(d));
  return out;
}

Vec3 read_vec3(Reader& r, const char* key, double bound) {
  const auto v = r.numbers(key, 3);
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    if (std::abs(v[i]) > bound)
      r.fail(key, std::string("component ") + kAxis[i] + " = " + json::format_number(v[i]) +
                      " is beyond +-" + json::format_number(bound));
  }
  return Vec3(v[0], v[1], v[2]);
}

namespace {

void read_magnetics(Reader m, Scenario& s) {
  s.earth_field_gauss = read_vec3(m, "earth_field_gauss", 2.0);
  if (s.earth_field_gauss.head<2>().norm() < 0.01) {
    m.fail("earth_field_gauss", "horizontal component below 0.01 G: no compass heading");
  }
  for (Reader r : m.objects("manholes", false)) {
    r.string_or("name", "");
    Dipole d;
    const Vec2 p = to_vec(r.point("position"));
    d.position_m = Vec3(p.x(), p.y(), -r.number("depth_m", 0.0, 20.0));
    d.moment_am2 = read_vec3(r, "moment_am2", 1e5);
    r.finish();
    s.manholes.push_back(d);
  }
  const Vec3 earth_dir = s.earth_field_gauss.normalized();
  for (Reader r : m.objects("disturbed_areas", false)) {
    DisturbedArea a;
    a.name = r.string("name");
    a.polygon = read_points(r, "polygon", 3);
    const double density = r.number("density_per_m2", 0.0, 50.0);
    const double mmin = r.number("moment_min_am2", 0.0, 1e4);
    const double mmax = r.number("moment_max_am2", 0.0, 1e4);
    if (mmax < mmin)
      r.fail("moment_max_am2", "value " + json::format_number(mmax) + " is below moment_min_am2 (" +
                                   json::format_number(mmin) + ")");
    const double dmin = r.number("depth_min_m", 0.0, 20.0);
    const double dmax = r.number("depth_max_m", 0.0, 20.0);
    if (dmax < dmin)
      r.fail("depth_max_m", "value " + json::format_number(dmax) + " is below depth_min_m (" +
                                json::format_number(dmin) + ")");
    const double induced = r.number_or("induced_fraction", 0.5, 0.0, 1.0);
    Rng rng(static_cast<std::uint64_t>(r.integer("seed", 0, std::int64_t{1} << 53)),
            stream_id("disturbed_area"));
    r.finish();
    const double area = polygon_area(a.polygon);
    const auto count = static_cast<std::size_t>(std::llround(area * density));
    if (count > 200000) r.fail("density_per_m2", "more than 200000 dipoles in the area");
    Vec2 lo = a.polygon[0], hi = a.polygon[0];
    for (const Vec2& p : a.polygon) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    std::size_t tries = 0;
    while (a.dipoles.size() < count && tries++ < count * 100) {
      const Vec2 p(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()));
      if (!point_in_polygon(p, a.polygon)) continue;
      Vec3 rnd(rng.gaussian(), rng.gaussian(), rng.gaussian());
      rnd.normalize();
      Vec3 dir = induced * earth_dir + (1.0 - induced) * rnd;
      if (dir.norm() < 1e-9) dir = earth_dir;
      Dipole d;
      d.position_m = Vec3(p.x(), p.y(), -rng.uniform(dmin, dmax));
      d.moment_am2 = dir.normalized() * rng.uniform(mmin, mmax);
      a.dipoles.push_back(d);
    }
    s.disturbed_areas.push_back(std::move(a));
  }
  m.finish();
}

void read_pedestrians(Reader& root, Scenario& s) {
  for (Reader r : root.objects("pedestrians", false)) {
    PedestrianGroup g;
    g.name = r.string("name");
    const std::string b = r.string("behaviour");
    if (b == "walk_past") g.behaviour = Behaviour::kWalkPast;
    else if (b == "cross") g.behaviour = Behaviour::kCross;
    else if (b == "follow") g.behaviour = Behaviour::kFollow;
    else if (b == "alongside") g.behaviour = Behaviour::kAlongside;
    else r.fail("behaviour", "\"" + b + "\" is not one of walk_past, cross, follow, alongside");
    g.count = static_cast<int>(r.integer_or("count", 1, 1, 100));
    g.speed_mps = r.number_or("speed_mps", g.speed_mps, 0.05, 5.0);
    g.radius_m = r.number_or("radius_m", g.radius_m, 0.05, 1.0);
    g.spacing_m = r.number_or("spacing_m", g.spacing_m, 0.2, 20.0);
    g.start_time_s = r.number_or("start_time_s", -1.0, 0.0, 1e6);
    g.trigger_along_m = r.number_or("trigger_along_m", -1.0, 0.0, 1e6);
    if ((g.start_time_s >= 0) == (g.trigger_along_m >= 0)) {
      r.fail_at(r.value(), r.path(), "give exactly one of start_time_s, trigger_along_m");
    }
    g.at_along_m = r.number_or("at_along_m", 0.0, -1e5, 1e6);
    if (g.behaviour == Behaviour::kWalkPast || g.behaviour == Behaviour::kCross) {
      if (!r.has("at_along_m")) r.fail("at_along_m", "missing required field");
    }
    g.lateral_m = r.number_or("lateral_m", g.lateral_m, -100.0, 100.0);
    g.distance_m = r.number_or("distance_m", g.distance_m, 0.1, 1e5);
    g.gap_m = r.number_or("gap_m", g.gap_m, -20.0, 20.0);
    g.oncoming = r.boolean_or("oncoming", true);
    g.jitter_m = r.number_or("jitter_m", g.jitter_m, 0.0, 5.0);
    g.seed = static_cast<std::uint64_t>(r.integer_or("seed", 1, 0, std::int64_t{1} << 53));
    g.days = read_days(r);
    r.finish();
    s.pedestrians.push_back(g);
  }
}

void read_robot(Reader r, Scenario& s) {
  RobotSpec& p = s.robot;
  p.wheel_base_m = r.number_or("wheel_base_meters", p.wheel_base_m, 0.05, 5.0);
  p.wheel_base_error = r.number_or("wheel_base_error", p.wheel_base_error, -0.2, 0.2);
  p.wheel_radius_m = r.number_or("wheel_radius_meters", p.wheel_radius_m, 0.01, 2.0);
  p.encoder_ticks_per_rev =
      static_cast<int>(r.integer_or("encoder_ticks_per_revolution", p.encoder_ticks_per_rev, 1, 10000000));
  p.left_scale_error = r.number_or("left_scale_error", p.left_scale_error, -0.2, 0.2);
  p.right_scale_error = r.number_or("right_scale_error", p.right_scale_error, -0.2, 0.2);
  p.wheel_noise_m_per_sqrt_m =
      r.number_or("wheel_noise_m_per_sqrt_m", p.wheel_noise_m_per_sqrt_m, 0.0, 0.5);
  p.speed_mps = r.number_or("speed_mps", p.speed_mps, 0.05, 5.0);
  p.max_accel_mps2 = r.number_or("max_accel_mps2", p.max_accel_mps2, 0.05, 20.0);
  p.length_m = r.number_or("length_meters", p.length_m, 0.1, 5.0);
  p.width_m = r.number_or("width_meters", p.width_m, 0.1, 5.0);
  p.physics_rate_hz = r.number_or("physics_rate_hz", p.physics_rate_hz, 200.0, 10000.0);
  for (Reader q : r.objects("slip_patches", false)) {
    SlipPatch sp;
    sp.polygon = read_points(q, "polygon", 3);
    sp.left_slip = q.number("left_slip", 0.0, 0.5);
    sp.right_slip = q.number("right_slip", 0.0, 0.5);
    q.finish();
    p.slip_patches.push_back(sp);
  }
  p.mass_kg = r.number_or("mass_kg", p.mass_kg, 1.0, 10000.0);
  p.rolling_resistance = r.number_or("rolling_resistance", p.rolling_resistance, 0.0, 0.5);
  p.wheel_torque_nm_per_ampere =
      r.number_or("wheel_torque_nm_per_ampere", p.wheel_torque_nm_per_ampere, 0.01, 1000.0);
  p.driven_wheel_load_share =
      r.number_or("driven_wheel_load_share", p.driven_wheel_load_share, 0.05, 0.5);
  p.slip_stiffness = r.number_or("slip_stiffness", p.slip_stiffness, 0.0, 1000.0);
  p.command_latency_s = r.number_or("command_latency_seconds", p.command_latency_s, 0.0, 1.0);
  p.velocity_time_constant_s =
      r.number_or("velocity_time_constant_seconds", p.velocity_time_constant_s, 0.0, 5.0);
  if (p.slip_stiffness > 0 && p.slip_stiffness < 1)
    r.fail("slip_stiffness", "value " + json::format_number(p.slip_stiffness) +
                                 " is below 1 (0 = no traction slip)");
  r.finish();
}

void read_sensors(Reader r, Scenario& s) {
  Reader m(r.value(), "", "");
  if (r.optional_object("magnetometer", &m)) {
    MagnetometerSpec& g = s.magnetometer;
    g.rate_hz = m.number_or("rate_hz", g.rate_hz, 1.0, 1000.0);
    g.bz_noise_gauss = m.number_or("bz_noise_gauss", g.bz_noise_gauss, 0.0, 0.1);
    g.heading_noise_rad = m.degrees_or("heading_noise_degrees", g.heading_noise_rad * 180 / M_PI, 0.0, 30.0);
    g.bz_bias_gauss = m.number_or("bz_bias_gauss", g.bz_bias_gauss, -0.1, 0.1);
    g.heading_bias_rad = m.degrees_or("heading_bias_degrees", g.heading_bias_rad * 180 / M_PI, -30.0, 30.0);
    g.heading_drift_sigma_rad =
        m.degrees_or("heading_drift_sigma_degrees", g.heading_drift_sigma_rad * 180 / M_PI, 0.0, 30.0);
    g.heading_drift_time_constant_s = m.number_or(
        "heading_drift_time_constant_seconds", g.heading_drift_time_constant_s, 1.0, 1e6);
    g.height_m = m.number_or("height_meters", g.height_m, 0.0, 3.0);
    g.forward_offset_m = m.number_or("forward_offset_meters", g.forward_offset_m, -2.0, 2.0);
    g.motor_coupling_gauss_per_ampere = m.number_or(
        "motor_coupling_gauss_per_ampere", g.motor_coupling_gauss_per_ampere, 0.0, 0.1);
    g.bz_temperature_coefficient_gauss_per_kelvin =
        m.number_or("bz_temperature_coefficient_gauss_per_kelvin",
                    g.bz_temperature_coefficient_gauss_per_kelvin, -0.01, 0.01);
    g.ambient_temperature_sigma_kelvin = m.number_or(
        "ambient_temperature_sigma_kelvin", g.ambient_temperature_sigma_kelvin, 0.0, 50.0);
    g.self_heating_kelvin = m.number_or("self_heating_kelvin", g.self_heating_kelvin, 0.0, 100.0);
    g.self_heating_time_constant_s = m.number_or(
        "self_heating_time_constant_seconds", g.self_heating_time_constant_s, 1.0, 1e6);
    g.tilt_effects = m.boolean_or("tilt_effects", g.tilt_effects);
    g.bz_tilt_compensated = m.boolean_or("bz_tilt_compensated", g.bz_tilt_compensated);
    g.tilt_filter_time_constant_s = m.number_or(
        "tilt_filter_time_constant_seconds", g.tilt_filter_time_constant_s, 0.0, 100.0);
    m.finish();
  }
  Reader l(r.value(), "", "");
  if (r.optional_object("lidar", &l)) {
    LidarSpec& g = s.lidar;
    g.rate_hz = l.number_or("rate_hz", g.rate_hz, 1.0, 200.0);
    g.beams = static_cast<int>(l.integer_or("beams", g.beams, 2, 100000));
    g.fov_rad = l.degrees_or("fov_degrees", 270.0, 1.0, 360.0);
    g.usable_fov_rad = l.degrees_or("usable_fov_degrees", 180.0, 1.0, 360.0);
    g.range_min_m = l.number_or("range_min_meters", g.range_min_m, 0.0, 10.0);
    g.range_max_m = l.number_or("range_max_meters", g.range_max_m, g.range_min_m + 0.01, 200.0);
    g.noise_sigma_near_m = l.number_or("noise_sigma_near_meters", g.noise_sigma_near_m, 0.0, 1.0);
    g.noise_sigma_far_m = l.number_or("noise_sigma_far_meters", g.noise_sigma_far_m, 0.0, 1.0);
    g.near_limit_m = l.number_or("near_limit_meters", g.near_limit_m, 0.0, 200.0);
    g.dropout_probability = l.number_or("dropout_probability", g.dropout_probability, 0.0, 1.0);
    g.forward_offset_m = l.number_or("forward_offset_meters", g.forward_offset_m, -2.0, 2.0);
    g.beam_divergence_rad =
        l.degrees_or("beam_divergence_degrees", g.beam_divergence_rad * 180 / M_PI, 0.0, 5.0);
    g.mixed_pixel_max_separation_m = l.number_or(
        "mixed_pixel_max_separation_meters", g.mixed_pixel_max_separation_m, 0.0, 10.0);
    g.incidence_noise = l.boolean_or("incidence_noise", g.incidence_noise);
    g.sweep_period_s = l.number_or("sweep_period_seconds", g.sweep_period_s, 0.0, 1.0);
    g.surface_effects = l.boolean_or("surface_effects", g.surface_effects);
    g.height_m = l.number_or("height_meters", g.height_m, 0.05, 5.0);
    g.ground_strikes = l.boolean_or("ground_strikes", g.ground_strikes);
    l.finish();
  }
  r.finish();
}

}  // namespace

void apply_clean_defaults(Scenario& s) {
  s.clean = true;
  s.lidar.beam_divergence_rad = 0;
  s.lidar.mixed_pixel_max_separation_m = 0;
  s.lidar.incidence_noise = false;
  s.lidar.sweep_period_s = 0;
  s.lidar.surface_effects = false;
  s.magnetometer.motor_coupling_gauss_per_ampere = 0;
  s.magnetometer.bz_temperature_coefficient_gauss_per_kelvin = 0;
  s.robot.slip_stiffness = 0;
  s.terrain.roughness_sigma_m = 0;
  s.lidar.ground_strikes = false;
  s.magnetometer.tilt_effects = false;
  s.robot.command_latency_s = 0;
  s.robot.velocity_time_constant_s = 0;
  s.facades.column_spacing_m = 0;
}

const DaySpec* Scenario::find_day(int day) const {
  for (const DaySpec& d : days) {
    if (d.day == day) return &d;
  }
  return nullptr;
}

std::vector<Box> bicycles_on_day(const BicycleGroup& g, int day) {
  auto it = g.days.find(day);
  const BicycleVariant& v = it == g.days.end() ? g.default_variant : it->second;
  Rng rng(v.seed, stream_id(g.name));
  std::vector<Box> out;
  const double len = (g.to - g.from).norm();
  const Vec2 u = len > 0 ? Vec2((g.to - g.from) / len) : Vec2(1, 0);
  const Vec2 n(-u.y(), u.x());
  const double row_heading = std::atan2(u.y(), u.x());
  for (double d = 0; d <= len + 1e-9; d += g.spacing_m) {
    const double occupied = rng.uniform();
    const double jitter = rng.uniform(-1, 1);
    const double angle = rng.uniform(-1, 1);
    if (occupied >= v.occupancy) continue;
    Box b;
    // Slot centre: the bicycle's length axis crosses the row at its middle.
    b.center = g.from + d * u + (v.setback_m + v.position_jitter_m * jitter) * n;
    b.heading_rad = wrap_angle(row_heading + g.angle_rad + v.angle_jitter_rad * angle);
    b.length_m = g.length_m;
    b.width_m = g.width_m;
    out.push_back(b);
  }
  return out;
}

std::vector<Dipole> bicycle_dipoles(const BicycleGroup& g, int day, const Vec3& earth_field_gauss) {
  std::vector<Dipole> out;
  if (g.induced_moment_am2 <= 0 && g.permanent_moment_am2 <= 0) return out;
  auto it = g.days.find(day);
  const BicycleVariant& v = it == g.days.end() ? g.default_variant : it->second;
  // Its own stream (not the slots' draw): the geometry stays what it was without magnetics.
  Rng rng(v.seed, stream_id(g.name + " magnetics"));
  const Vec3 earth_dir = earth_field_gauss.normalized();
  for (const Box& b : bicycles_on_day(g, day)) {
    Vec3 perm(rng.gaussian(), rng.gaussian(), rng.gaussian());
    perm = perm.norm() > 1e-12 ? Vec3(perm.normalized()) : Vec3(1, 0, 0);
    Dipole d;
    d.position_m = Vec3(b.center.x(), b.center.y(), g.dipole_height_m);
    d.moment_am2 = g.induced_moment_am2 * earth_dir + g.permanent_moment_am2 * perm;
    out.push_back(d);
  }
  return out;
}

namespace {

// The days (at least the teach day), the teach and the repeat day.
void read_day_list(Reader& root, Scenario& s) {
  for (Reader d : root.objects("days", true)) {
    DaySpec day;
    day.day = static_cast<int>(d.integer("day", 0, 100000));
    day.name = d.string_or("name", "");
    day.earth_field_offset_gauss = d.has("earth_field_offset_gauss")
                                       ? read_vec3(d, "earth_field_offset_gauss", 0.1)
                                       : Vec3::Zero();
    d.finish();
    if (s.find_day(day.day)) d.fail("day", "day " + std::to_string(day.day) + " listed twice");
    s.days.push_back(day);
  }
  if (s.days.empty()) root.fail("days", "needs at least one day (the teach day)");
  s.teach_day = static_cast<int>(root.integer_or("teach_day", 0, 0, 100000));
  s.repeat_day = static_cast<int>(root.integer_or("repeat_day", s.teach_day, 0, 100000));
  if (!s.find_day(s.teach_day)) root.fail("teach_day", "not listed in days");
  if (!s.find_day(s.repeat_day)) root.fail("repeat_day", "not listed in days");
}

// Sensor outages ("faults"): a sensor silent from .. to on some days.
void read_faults(Reader& root, Scenario& s) {
  for (Reader f : root.objects("faults", false)) {
    SensorOutage o;
    const std::string sensor = f.string("sensor");
    if (sensor == "odometry") o.sensor = SensorOutage::Sensor::kOdometry;
    else if (sensor == "magnetometer") o.sensor = SensorOutage::Sensor::kMagnetometer;
    else if (sensor == "lidar") o.sensor = SensorOutage::Sensor::kLidar;
    else f.fail("sensor", "\"" + sensor + "\" is not one of odometry, magnetometer, lidar");
    o.from_s = f.number("from_seconds", 0.0, 1e7);
    o.to_s = f.number("to_seconds", 0.0, 1e7);
    if (!(o.to_s > o.from_s)) f.fail("to_seconds", "must be after from_seconds");
    o.days = read_days(f);
    f.finish();
    s.sensor_outages.push_back(o);
  }
}

// The desired path: at least two points, no two consecutive ones coinciding.
void read_desired_path(Reader& root, Scenario& s) {
  s.desired_path = read_points(root, "desired_path", 2);
  for (std::size_t i = 1; i < s.desired_path.size(); ++i) {
    if ((s.desired_path[i] - s.desired_path[i - 1]).norm() < 1e-6) {
      root.fail("desired_path", "points " + std::to_string(i - 1) + " and " + std::to_string(i) +
                                    " coincide");
    }
  }
}

// Every day a bicycle group, a vehicle or a group of people lists must be declared.
void check_declared_days(const Scenario& s) {
  const std::string& source = s.source;
  std::set<int> declared;
  for (const auto& d : s.days) declared.insert(d.day);
  for (std::size_t i = 0; i < s.bicycle_groups.size(); ++i) {
    for (const auto& [day, v] : s.bicycle_groups[i].days) {
      if (!declared.count(day)) {
        throw ScenarioError(source + ": world.bicycle_groups[" + std::to_string(i) +
                            "].days: day " + std::to_string(day) + " is not listed in days");
      }
    }
  }
  // A vehicle or a group of people on a day that is not declared would silently never appear.
  auto check_days = [&](const std::vector<int>& days, const std::string& path) {
    for (int day : days) {
      if (!declared.count(day))
        throw ScenarioError(source + ": " + path + ".days: day " + std::to_string(day) +
                            " is not listed in days");
    }
  };
  for (std::size_t i = 0; i < s.vehicles.size(); ++i)
    check_days(s.vehicles[i].days, "world.vehicles[" + std::to_string(i) + "]");
  for (std::size_t i = 0; i < s.pedestrians.size(); ++i)
    check_days(s.pedestrians[i].days, "pedestrians[" + std::to_string(i) + "]");
}

}  // namespace

std::shared_ptr<const Scenario> parse_scenario_text(const std::string& text,
                                                    const std::string& source) {
  const json::Value doc = json::parse(text, source);
  auto s = std::make_shared<Scenario>();
  s->source = source;
  Reader root(doc, "", source);
  s->name = root.string("name");
  s->description = root.string_or("description", "");
  // Realism first: "clean" changes the defaults of every error source added for issue 26 to
  // off (keys given explicitly still count), so the world is the one before them.
  const std::string realism = root.string_or("realism", "full");
  if (realism == "clean") {
    apply_clean_defaults(*s);
  } else if (realism != "full") {
    root.fail("realism", "\"" + realism + "\" is not one of full, clean");
  }
  read_day_list(root, *s);
  read_world(root.object("world"), *s);
  read_magnetics(root.object("magnetics"), *s);
  read_pedestrians(root, *s);
  read_faults(root, *s);
  read_desired_path(root, *s);
  Reader robot(doc, "", source);
  if (root.optional_object("robot", &robot)) read_robot(robot, *s);
  Reader sensors(doc, "", source);
  if (root.optional_object("sensors", &sensors)) read_sensors(sensors, *s);
  root.finish();
  check_declared_days(*s);
  return s;
}

std::shared_ptr<const Scenario> load_scenario_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the scenario file");
  std::ostringstream buf;
  buf << in.rdbuf();
  return parse_scenario_text(buf.str(), path);
}

std::string resolve_scenario(const std::string& name_or_path, const std::string& scenarios_dir) {
  const bool is_path = name_or_path.find('/') != std::string::npos ||
                       (name_or_path.size() > 5 &&
                        name_or_path.compare(name_or_path.size() - 5, 5, ".json") == 0);
  if (is_path) return name_or_path;
  return scenarios_dir + "/" + name_or_path + ".json";
}

}  // namespace magnav::sim
