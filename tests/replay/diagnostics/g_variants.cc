// Diagnostic: the paper's g (min |y| in the window) against robust variants (a quantile of |y|).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include "server/drivers/replay/carmen_revisits.h"
using namespace magnav;
double gq(const replay::CarmenScan& s, bool left, double R, double alpha, double q) {
  std::vector<double> ys;
  for (size_t i = 0; i < s.ranges_m.size(); ++i) {
    double b = s.start_angle_rad + i * s.angle_increment_rad, r = s.ranges_m[i];
    if (!(r > 0 && r < s.max_range_m && r <= R)) continue;
    bool in = left ? (b >= M_PI / 2 - alpha - 1e-9 && b <= M_PI / 2 + 1e-9) : (b >= -M_PI / 2 - 1e-9 && b <= -M_PI / 2 + alpha + 1e-9);
    if (in) ys.push_back(std::fabs(r * std::sin(b)));
  }
  if (ys.empty()) return NAN;
  std::sort(ys.begin(), ys.end());
  return ys[(size_t)std::floor(q * (ys.size() - 1))];
}
int main(int argc, char** argv) {
  auto log = replay::load_carmen_log(argv[1]);
  replay::CarmenRevisitOptions o;
  auto r = replay::evaluate_carmen_revisits(log.value(), o);
  std::vector<const replay::CarmenScan*> front;
  for (auto& s : log->scans) if (s.laser_id == 1) front.push_back(&s);
  for (double q : {0.0, 0.1, 0.25, 0.5}) {
    std::vector<double> e; int both = 0;
    for (auto& v : r->revisits) {
      auto& m = *front[v.map]; auto& c = *front[v.current];
      double gln = gq(m, true, 6, M_PI / 6, q), glt = gq(c, true, 6, M_PI / 6, q);
      double grn = gq(m, false, 6, M_PI / 6, q), grt = gq(c, false, 6, M_PI / 6, q);
      if (std::isnan(gln) || std::isnan(glt) || std::isnan(grn) || std::isnan(grt)) continue;
      if (std::fabs(gln - glt) > 1 || std::fabs(grn - grt) > 1) continue;
      ++both;
      e.push_back(std::fabs(0.5 * ((gln - glt) + (grt - grn)) - v.true_offset_m));
    }
    std::sort(e.begin(), e.end());
    std::printf("q %.2f: both usable %d, median %.3f p90 %.3f\n", q, both, e.empty() ? NAN : e[e.size() / 2], e.empty() ? NAN : e[(size_t)(0.9 * (e.size() - 1))]);
  }
}
