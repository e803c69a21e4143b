// Diagnostic: one line per CARMEN revisit (issue 6) with the map scan, distance, heading
// difference, along-track and true lateral offset, both scans' g = (gl, gr), the per-side
// offsets, the estimate and its error, and where in each window the minimum |y| return lies
// (bearing and forward distance x: 60 deg is the window's front edge, 90 deg abeam), in the
// frame the windows use (the route frame: the current scan turned by the heading difference; the
// point search does not lay the window back along the path, so the node frame is not offered).
// Usage: carmen_revisit_table LOG [robot]
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "server/drivers/replay/carmen_revisits.h"

using namespace magnav;

namespace {

// The minimum-|y| return of one window, as nav::compute_lateral_distances selects it, with the
// scan turned by rotation (the route frame; 0 for the map scan and in the robot frame).
std::string min_point(const replay::CarmenScan& s, bool left, const nav::LateralWindowOptions& w,
                      double rotation) {
  const nav::LidarScan scan = replay::to_lidar_scan(s);
  double best = INFINITY, bearing = 0.0, range = 0.0;
  const double lo = left ? M_PI / 2 - w.angle_radians : -M_PI / 2;
  const double hi = left ? M_PI / 2 : -M_PI / 2 + w.angle_radians;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double b =
        scan.angle_min_rad + static_cast<double>(i) * scan.angle_increment_rad + rotation;
    const double r = scan.ranges_m[i];
    if (!scan.valid[i] || r > w.range_meters || b < lo - 1e-9 || b > hi + 1e-9) continue;
    if (std::fabs(r * std::sin(b)) < best) {
      best = std::fabs(r * std::sin(b));
      bearing = b;
      range = r;
    }
  }
  if (!std::isfinite(best)) return "      absent      ";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+4.0fdeg x %4.2f", bearing * 180.0 / M_PI,
                range * std::cos(bearing));
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s LOG\n", argv[0]);
    return 2;
  }
  const auto log = replay::load_carmen_log(argv[1]);
  if (!log) return std::fprintf(stderr, "%s\n", log.error().c_str()), 1;
  replay::CarmenRevisitOptions o;
  o.windows.frame = argc > 2 && std::string(argv[2]) == "robot" ? nav::LateralFrame::kRobot
                                                                 : nav::LateralFrame::kRoute;
  const auto r = replay::evaluate_carmen_revisits(log.value(), o);
  if (!r) return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
  std::vector<const replay::CarmenScan*> front;
  for (const auto& s : log->scans) {
    if (s.laser_id == o.laser_id) front.push_back(&s);
  }
  std::printf("# line map_line dist_m dhead_rad along_m true_m | gl_n gl_t gr_n gr_t | left_m "
              "right_m est_m err_m usable | min|y| left map, now | right map, now\n");
  for (const auto& v : r->revisits) {
    const auto& m = r->scans[v.map];
    const auto& c = r->scans[v.current];
    std::printf("%5d %5d %4.2f %+5.2f %+5.2f %+5.2f | %4.2f %4.2f %4.2f %4.2f | %+5.2f %+5.2f "
                "%+5.2f %+5.2f %d | %s, %s | %s, %s\n",
                c.line, m.line, v.distance_m, v.heading_difference_rad, v.along_offset_m,
                v.true_offset_m, m.g.left.g_m, v.now_g.left.g_m, m.g.right.g_m, v.now_g.right.g_m,
                v.left_offset_m, v.right_offset_m, v.estimate_m, v.error_m, v.usable_windows,
                min_point(*front[v.map], true, o.windows, 0.0).c_str(),
                min_point(*front[v.current], true, o.windows, v.now_g.left.rotation_rad).c_str(),
                min_point(*front[v.map], false, o.windows, 0.0).c_str(),
                min_point(*front[v.current], false, o.windows, v.now_g.right.rotation_rad).c_str());
  }
  std::printf("# both usable: n %zu median %.3f p90 %.3f\n", r->both.count, r->both.median,
              r->both.p90);
}
