// Diagnostic: the lateral-offset error on CARMEN revisits in the robot frame and in the route
// frame, the latter with the heading difference perturbed by N(0, sigma) (50 draws per sigma):
// what the route frame is worth when the navigator's heading error is itself noisy; and the node
// frame with the along-track offset perturbed by N(0, sigma). The estimate is the navigator's
// (nav::lateral_offset with the front-edge gains) on the revisits both of whose sides pass the
// paper's rule, one left without an estimate counting as its whole offset.
// Usage: frame_noise LOG [off]   (off: the front-edge correction off)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include "nav/navigators.h"
#include "server/drivers/replay/carmen_revisits.h"
using namespace magnav;
int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const auto log = replay::load_carmen_log(argv[1]);
  if (!log) return std::fprintf(stderr, "%s\n", log.error().c_str()), 1;
  replay::CarmenRevisitOptions o;
  o.windows.frame = nav::LateralFrame::kRobot;
  o.windows.front_edge_correction = !(argc > 2 && std::string(argv[2]) == "off");
  const auto r = replay::evaluate_carmen_revisits(log.value(), o);
  if (!r) return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
  std::vector<const replay::CarmenScan*> front;
  for (const auto& s : log->scans) if (s.laser_id == o.laser_id) front.push_back(&s);
  std::printf("robot frame: both usable %d, median %.3f m\n", r->both_usable, r->both.median);
  // Mean over the draws of the median |error| on revisits with both windows usable, the current
  // scan's windows turned by the heading difference + heading noise and laid back by the
  // along-track offset + along noise (times `shift`: 0 for the route frame, 1 for the node frame).
  auto mean_median = [&](double heading_sigma_rad, double along_sigma_m, double shift) {
    double sum = 0.0, sum90 = 0.0;
    const int draws = heading_sigma_rad == 0.0 && along_sigma_m == 0.0 ? 1 : 50;
    for (int seed = 1; seed <= draws; ++seed) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> heading_noise(0.0, heading_sigma_rad);
      std::normal_distribution<double> along_noise(0.0, along_sigma_m);
      std::vector<double> e;
      for (const auto& v : r->revisits) {
        const auto& map = r->scans[v.map].g;
        const double turn = v.heading_difference_rad + heading_noise(rng);
        const double along = shift * (v.along_offset_m + along_noise(rng));
        const nav::LateralDistances now = nav::compute_lateral_distances(
            replay::to_lidar_scan(*front[v.current]), o.windows, turn, along);
        const double limit = o.usable_difference_meters;
        const auto& ml = map.left;
        const auto& mr = map.right;
        const bool ok = !std::isnan(ml.g_m) && !std::isnan(now.left.g_m) && !std::isnan(mr.g_m) &&
                        !std::isnan(now.right.g_m) && std::fabs(ml.g_m - now.left.g_m) <= limit &&
                        std::fabs(mr.g_m - now.right.g_m) <= limit;
        if (!ok) continue;
        const double est = nav::lateral_offset(ml.g_m, now.left.g_m, mr.g_m, now.right.g_m,
                                               now.left.gain, now.right.gain);
        e.push_back(std::isnan(est) ? -v.true_offset_m : est - v.true_offset_m);
      }
      sum += replay::summarize_abs(e).median;
      sum90 += replay::summarize_abs(e).p90;
    }
    return std::pair<double, double>(sum / draws, sum90 / draws);
  };
  for (double sigma_deg : {0.0, 1.0, 2.0, 3.0, 5.0}) {
    const auto [median, p90] = mean_median(sigma_deg * M_PI / 180.0, 0.0, 0.0);
    std::printf("route frame, heading noise %.0f deg: mean median %.3f m, p90 %.3f m\n", sigma_deg,
                median, p90);
  }
  // The node frame lays the window back by the along-track offset, which a navigator knows only
  // as well as its localizer: the offset perturbed by N(0, sigma), the heading exact.
  for (double sigma_m : {0.0, 0.05, 0.1, 0.2, 0.3}) {
    const auto [median, p90] = mean_median(0.0, sigma_m, 1.0);
    std::printf("node frame, along noise %.2f m: mean median %.3f m, p90 %.3f m\n", sigma_m, median,
                p90);
  }
}
