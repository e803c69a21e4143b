// Diagnostic: are the SLAM-corrected poses of a revisit pair consistent with the two scans?
// Transforms the current scan into the map scan's frame with the relative pose from the log,
// then searches a lateral shift s (map frame y) that minimizes the median nearest-neighbour
// distance. s_best ~ 0 means the poses agree with the scans.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>
#include "server/drivers/replay/carmen_revisits.h"
using namespace magnav;
struct P { double x, y; };
std::vector<P> points(const replay::CarmenScan& s) {
  std::vector<P> out;
  for (size_t i = 0; i < s.ranges_m.size(); ++i) {
    double r = s.ranges_m[i]; if (r <= 0 || r > 8) continue;
    double b = s.start_angle_rad + i * s.angle_increment_rad;
    out.push_back({r * std::cos(b), r * std::sin(b)});
  }
  return out;
}
double med_nn(const std::vector<P>& a, const std::vector<P>& b, double sx, double sy, double th) {
  std::vector<double> d;
  for (auto& p : a) {
    double x = std::cos(th) * p.x - std::sin(th) * p.y + sx, y = std::sin(th) * p.x + std::cos(th) * p.y + sy;
    double best = 1e9;
    for (auto& q : b) best = std::min(best, std::hypot(x - q.x, y - q.y));
    d.push_back(best);
  }
  std::sort(d.begin(), d.end());
  return d.empty() ? 1e9 : d[d.size() / 2];
}
int main(int argc, char** argv) {
  auto log = replay::load_carmen_log(argv[1]);
  replay::CarmenRevisitOptions o;
  auto r = replay::evaluate_carmen_revisits(log.value(), o);
  std::vector<const replay::CarmenScan*> front;
  for (auto& s : log->scans) if (s.laser_id == 1) front.push_back(&s);
  std::vector<double> pose_vs_scan, g_vs_scan, g_vs_pose;
  for (auto& v : r->revisits) {
    if (v.usable_windows != 2) continue;
    auto& m = *front[v.map]; auto& c = *front[v.current];
    auto pm = points(m), pc = points(c);
    double dx = c.pose.x_m - m.pose.x_m, dy = c.pose.y_m - m.pose.y_m, th = m.pose.theta_rad;
    double lx = std::cos(th) * dx + std::sin(th) * dy, ly = -std::sin(th) * dx + std::cos(th) * dy;
    double dh = std::remainder(c.pose.theta_rad - th, 2 * M_PI);
    double at_pose = med_nn(pc, pm, lx, ly, dh);
    // search full 3-DOF around the pose: lateral, along, heading
    double best = 1e9, bs = 0, bx = 0, bh = 0;
    for (double s = -0.6; s <= 0.6001; s += 0.02)
      for (double a = -0.3; a <= 0.3001; a += 0.05)
        for (double h = -0.06; h <= 0.0601; h += 0.02) {
          double v2 = med_nn(pc, pm, lx + a, ly + s, dh + h);
          if (v2 < best) { best = v2; bs = s; bx = a; bh = h; }
        }
    double scan_offset = ly + bs;
    std::printf("cur %4zu map %4zu pose lat %+.3f scan-matched lat %+.3f (da %+.2f dh %+.2f) nn %.3f->%.3f | g est %+.3f\n",
                v.current, v.map, ly, scan_offset, bx, bh, at_pose, best, v.estimate_m);
    pose_vs_scan.push_back(std::fabs(bs));
    g_vs_scan.push_back(std::fabs(v.estimate_m - scan_offset));
    g_vs_pose.push_back(std::fabs(v.error_m));
  }
  auto med = [](std::vector<double> v) { std::sort(v.begin(), v.end()); return v.empty() ? NAN : v[v.size() / 2]; };
  std::printf("n %zu: median |pose lat - scan-matched lat| %.3f, median |g est - scan-matched| %.3f, median |g est - pose| %.3f\n",
              pose_vs_scan.size(), med(pose_vs_scan), med(g_vs_scan), med(g_vs_pose));
}
