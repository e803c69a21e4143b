// The "world" object of a scenario file: solid geometry and its surfaces, materials, terrain,
// facades, rows of trees or poles, bicycle groups, vehicles.
#include <algorithm>
#include <cmath>

#include "server/drivers/sim/rng.h"
#include "server/drivers/sim/scenario_fields.h"

namespace magnav::sim {
namespace {

using json::Reader;

BicycleVariant read_variant(Reader r, const BicycleVariant& base) {
  BicycleVariant v = base;
  v.occupancy = r.number_or("occupancy", base.occupancy, 0.0, 1.0);
  v.seed = static_cast<std::uint64_t>(r.integer_or("seed", static_cast<std::int64_t>(base.seed), 0,
                                                   (std::int64_t{1} << 53)));
  v.setback_m = r.number_or("setback_m", base.setback_m, -10.0, 10.0);
  v.position_jitter_m = r.number_or("position_jitter_m", base.position_jitter_m, 0.0, 5.0);
  v.angle_jitter_rad = r.degrees_or("angle_jitter_degrees", base.angle_jitter_rad * 180 / M_PI, 0.0, 90.0);
  r.finish();
  return v;
}

Surface read_surface(Reader& r) {
  const std::string v = r.string_or("surface", "solid");
  if (v == "solid") return Surface::kSolid;
  if (v == "hedge") return Surface::kHedge;
  if (v == "glass") return Surface::kGlass;
  if (v == "dark") return Surface::kDark;
  r.fail("surface", "\"" + v + "\" is not one of solid, hedge, glass, dark");
  return Surface::kSolid;
}

void read_materials(Reader r, Materials& m) {
  m.hedge_mean_free_path_m =
      r.number_or("hedge_mean_free_path_meters", m.hedge_mean_free_path_m, 0.01, 10.0);
  m.hedge_roughness_m = r.number_or("hedge_roughness_meters", m.hedge_roughness_m, 0.0, 2.0);
  m.hedge_thickness_m = r.number_or("hedge_thickness_meters", m.hedge_thickness_m, 0.05, 20.0);
  m.glass_transmission = r.number_or("glass_transmission", m.glass_transmission, 0.0, 1.0);
  m.glass_specular_cone_rad = r.degrees_or("glass_specular_cone_degrees",
                                           m.glass_specular_cone_rad * 180 / M_PI, 0.0, 90.0);
  m.dark_reflectivity = r.number_or("dark_reflectivity", m.dark_reflectivity, 0.001, 1.0);
  r.finish();
}

void read_terrain(Reader r, TerrainSpec& t) {
  for (Reader q : r.objects("features", false)) {
    TerrainFeature f;
    f.name = q.string_or("name", "");
    f.from = to_vec(q.point("from"));
    f.to = to_vec(q.point("to"));
    f.height_m = q.number("height_meters", -5.0, 5.0);
    f.ramp_m = q.number_or("ramp_length_meters", 0.0, 0.0, 1000.0);
    f.half_width_m = q.number("half_width_meters", 0.01, 1000.0);
    f.side_ramp_m = q.number_or("side_ramp_length_meters", 0.0, 0.0, 1000.0);
    q.finish();
    t.features.push_back(f);
  }
  if (t.features.size() > 64) r.fail("features", "more than 64 terrain features");
  t.roughness_sigma_m = r.number_or("roughness_sigma_meters", t.roughness_sigma_m, 0.0, 0.1);
  t.roughness_cell_m = r.number_or("roughness_cell_meters", t.roughness_cell_m, 0.05, 100.0);
  t.roughness_seed = static_cast<std::uint64_t>(
      r.integer_or("roughness_seed", static_cast<std::int64_t>(t.roughness_seed), 0, std::int64_t{1} << 53));
  r.finish();
}

// Walls, buildings and circles with their surfaces.
void read_solids(Reader& w, Scenario& s) {
  for (Reader r : w.objects("walls", false)) {
    r.string_or("name", "");
    s.walls.push_back(read_points(r, "points", 2));
    s.wall_surfaces.push_back(read_surface(r));
    r.finish();
  }
  for (Reader r : w.objects("buildings", false)) {
    r.string_or("name", "");
    s.buildings.push_back(read_points(r, "points", 3));
    s.building_surfaces.push_back(read_surface(r));
    r.finish();
  }
  for (Reader r : w.objects("circles", false)) {
    r.string_or("name", "");
    CircleObstacle c;
    c.center = to_vec(r.point("center"));
    c.radius_m = r.number("radius_m", 0.01, 50.0);
    s.circles.push_back(c);
    s.circle_surfaces.push_back(read_surface(r));
    r.finish();
  }
}

void read_facades(Reader fac, FacadeSpec& f) {
  f.column_spacing_m = fac.number_or("column_spacing_meters", f.column_spacing_m, 0.0, 1000.0);
  f.column_depth_m = fac.number_or("column_depth_meters", f.column_depth_m, 0.0, 5.0);
  f.column_width_m = fac.number_or("column_width_meters", f.column_width_m, 0.01, 10.0);
  f.seed = static_cast<std::uint64_t>(fac.integer_or("seed", 1, 0, std::int64_t{1} << 53));
  if (f.column_spacing_m > 0 && f.column_spacing_m < 2 * f.column_width_m)
    fac.fail("column_spacing_meters", "value " + json::format_number(f.column_spacing_m) +
                                         " is less than twice column_width_meters (0 = flat facades)");
  fac.finish();
}

// Rows of circles (trees, poles) from `from` to `to`, jittered by their seed.
void read_circle_rows(Reader& w, Scenario& s) {
  for (Reader r : w.objects("circle_rows", false)) {
    r.string_or("name", "");
    const Vec2 from = to_vec(r.point("from"));
    const Vec2 to = to_vec(r.point("to"));
    const double spacing = r.number("spacing_m", 0.2, 1000.0);
    const double radius = r.number("radius_m", 0.01, 50.0);
    const double jitter = r.number_or("jitter_m", 0.0, 0.0, 10.0);
    const double radius_jitter = r.number_or("radius_jitter_m", 0.0, 0.0, 10.0);
    const Surface surface = read_surface(r);
    Rng rng(static_cast<std::uint64_t>(r.integer_or("seed", 1, 0, std::int64_t{1} << 53)),
            stream_id("circle_row"));
    r.finish();
    const double len = (to - from).norm();
    const Vec2 u = len > 0 ? Vec2((to - from) / len) : Vec2(1, 0);
    const Vec2 n(-u.y(), u.x());
    for (double d = 0; d <= len + 1e-9; d += spacing) {
      CircleObstacle c;
      c.center = from + d * u + jitter * rng.uniform(-1, 1) * n + jitter * rng.uniform(-1, 1) * u;
      c.radius_m = std::max(0.02, radius + radius_jitter * rng.uniform(-1, 1));
      s.circles.push_back(c);
      s.circle_surfaces.push_back(surface);
    }
  }
}

// A bicycle group's per-day variants (read_variant must not see "day": each is read through
// a copy that ignores it).
void read_bicycle_days(Reader& r, BicycleGroup* group) {
  BicycleGroup& g = *group;
  for (Reader d : r.objects("days", false)) {
    const int day = static_cast<int>(d.integer("day", 0, 100000));
    BicycleVariant v = g.default_variant;
    v.occupancy = d.number_or("occupancy", v.occupancy, 0.0, 1.0);
    v.seed = static_cast<std::uint64_t>(
        d.integer_or("seed", static_cast<std::int64_t>(v.seed), 0, std::int64_t{1} << 53));
    v.setback_m = d.number_or("setback_m", v.setback_m, -10.0, 10.0);
    v.position_jitter_m = d.number_or("position_jitter_m", v.position_jitter_m, 0.0, 5.0);
    v.angle_jitter_rad =
        d.degrees_or("angle_jitter_degrees", v.angle_jitter_rad * 180 / M_PI, 0.0, 90.0);
    d.finish();
    if (g.days.count(day)) d.fail("day", "day " + std::to_string(day) + " listed twice");
    g.days[day] = v;
  }
}

void read_bicycle_groups(Reader& w, Scenario& s) {
  for (Reader r : w.objects("bicycle_groups", false)) {
    BicycleGroup g;
    g.name = r.string("name");
    g.from = to_vec(r.point("from"));
    g.to = to_vec(r.point("to"));
    g.spacing_m = r.number_or("spacing_m", g.spacing_m, 0.2, 10.0);
    g.length_m = r.number_or("length_m", g.length_m, 0.3, 5.0);
    g.width_m = r.number_or("width_m", g.width_m, 0.05, 3.0);
    g.angle_rad = r.degrees_or("angle_degrees", 90.0, -180.0, 180.0);
    g.induced_moment_am2 =
        r.number_or("induced_moment_am2", s.clean ? 0.0 : g.induced_moment_am2, 0.0, 1e4);
    g.permanent_moment_am2 =
        r.number_or("permanent_moment_am2", s.clean ? 0.0 : g.permanent_moment_am2, 0.0, 1e4);
    g.dipole_height_m = r.number_or("dipole_height_m", g.dipole_height_m, 0.0, 5.0);
    Reader dv(r.value(), "", "");
    if (r.optional_object("default", &dv)) g.default_variant = read_variant(dv, g.default_variant);
    read_bicycle_days(r, &g);
    r.finish();
    s.bicycle_groups.push_back(g);
  }
}

void read_vehicles(Reader& w, Scenario& s) {
  for (Reader r : w.objects("vehicles", false)) {
    Vehicle v;
    v.name = r.string("name");
    v.kind = r.string_or("kind", "vehicle");
    v.pose.length_m = r.number("length_m", 0.5, 30.0);
    v.pose.width_m = r.number("width_m", 0.3, 5.0);
    if (r.has("path")) {
      v.path = read_points(r, "path", 2);
      v.speed_mps = r.number("speed_mps", 0.1, 30.0);
      v.start_s = r.number_or("start_s", 0.0, 0.0, 1e6);
      const Vec2 d = v.path.back() - v.path[v.path.size() - 2];
      v.pose.center = v.path.back();
      v.pose.heading_rad = std::atan2(d.y(), d.x());
    } else {
      v.pose.center = to_vec(r.point("center"));
      v.pose.heading_rad = r.degrees_or("heading_degrees", 0.0, -360.0, 360.0);
    }
    v.days = read_days(r);
    v.induced_moment_am2 = r.number_or("induced_moment_am2", 0.0, 0.0, 1e6);
    v.permanent_moment_am2 =
        r.has("permanent_moment_am2") ? read_vec3(r, "permanent_moment_am2", 1e6) : Vec3::Zero();
    v.dipole_count = static_cast<int>(r.integer_or("dipole_count", 3, 1, 100));
    v.dipole_height_m = r.number_or("dipole_height_m", 0.6, 0.0, 5.0);
    r.finish();
    s.vehicles.push_back(v);
  }
}

}  // namespace

void read_world(Reader w, Scenario& s) {
  read_solids(w, s);
  Reader mat(w.value(), "", "");
  if (w.optional_object("materials", &mat)) read_materials(mat, s.materials);
  Reader ter(w.value(), "", "");
  if (w.optional_object("terrain", &ter)) read_terrain(ter, s.terrain);
  Reader fac(w.value(), "", "");
  if (w.optional_object("facades", &fac)) read_facades(fac, s.facades);
  read_circle_rows(w, s);
  read_bicycle_groups(w, s);
  read_vehicles(w, s);
  w.finish();
}

}  // namespace magnav::sim
