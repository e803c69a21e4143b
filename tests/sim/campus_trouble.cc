// One repeat run per method on a scenario (default campus, repeat day 3 after teaching on day 0):
// prints where and why each single navigator meets trouble. Usage:
//   sim_campus_trouble [scenario.json] [seed]
#include <cstdio>
#include <cstdlib>
#include <map>

#include "nav/telemetry.h"
#include "tests/sim/repeat_run.h"

using namespace magnav;

int main(int argc, char** argv) {
  const std::string path =
      argc > 1 ? argv[1] : std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/campus.json";
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  try {
    auto sc = sim::load_scenario_file(path);
    const auto teach = sim::run_teach(sc, nav::NavOptions{}, seed);
    if (!teach.error.empty()) {
      std::fprintf(stderr, "teach failed: %s\n", teach.error.c_str());
      return 1;
    }
    std::printf("%s: taught %.1f m (%zu nodes) in %.0f s\n", path.c_str(), teach.map.length_m(),
                teach.map.size(), teach.duration_s);
    for (nav::Method m : {nav::Method::kOdometry, nav::Method::kGeometric, nav::Method::kMagnetic,
                          nav::Method::kMnpc, nav::Method::kDcs}) {
      const auto r = sim::testing::run_repeat(sc, teach, m, seed + 100);
      std::printf("\n== %-9s %s at along %.1f m, mean|lat| %.3f m (sd %.3f), %.0f s, stopped %.0f s%s\n",
                  std::string(nav::to_string(m)).c_str(),
                  r.done ? "COMPLETED" : (r.left_path ? "LEFT PATH" : (r.stuck ? "STUCK" : "TIMEOUT")),
                  (r.left_path || r.stuck) ? r.left_path_along_m : r.distance_m, r.mean_abs_lateral_m,
                  r.sd_lateral_m, r.duration_s, r.stopped_s, r.collided ? " (collided)" : "");
      // Per 25 m of route: worst lateral error, share of cycles with LIDAR / magnetometer
      // reliable, which navigator won most (dcs).
      std::map<int, std::array<double, 6>> bins;  // max|lat|, n, lidar ok, mag ok, mean d-along
      for (const auto& s : r.samples) {
        auto& b = bins[static_cast<int>(s.along_m / 25.0)];
        b[0] = std::max(b[0], std::abs(s.lateral_m));
        b[1] += 1;
        b[2] += s.lidar_reliable;
        b[3] += s.mag_reliable;
        b[4] += s.d_m - s.along_m;
        b[5] = std::max(b[5], std::abs(s.d_m - s.along_m));
      }
      std::printf("   along[m]  max|lat|[m]  lidar_ok  mag_ok  mean(d-along)[m]\n");
      for (const auto& [k, b] : bins) {
        std::printf("   %4d-%-4d  %8.2f  %8.0f%%  %5.0f%%  %8.2f\n", k * 25, k * 25 + 25, b[0],
                    100 * b[2] / b[1], 100 * b[3] / b[1], b[4] / b[1]);
      }
    }
    // The single navigators rarely get that far on campus: start each again just before the
    // disturbed slab (along 430 m, 20 m before it) to see what the field does to them.
    std::printf("\n-- restarted at along 430 m (20 m before the disturbed slab at 450-505 m) --\n");
    for (nav::Method m : {nav::Method::kMagnetic, nav::Method::kMnpc, nav::Method::kGeometric,
                          nav::Method::kDcs}) {
      const auto r = sim::testing::run_repeat(sc, teach, m, seed + 200, 2.5, 4000, 430.0);
      double max_slab = 0, max_before = 0;
      for (const auto& s : r.samples) {
        if (s.along_m >= 450 && s.along_m <= 505) max_slab = std::max(max_slab, std::abs(s.lateral_m));
        if (s.along_m >= 430 && s.along_m < 450) max_before = std::max(max_before, std::abs(s.lateral_m));
      }
      std::printf("== %-9s %s at along %.1f m; max|lat| 430-450: %.2f m, on the slab 450-505: %.2f m\n",
                  std::string(nav::to_string(m)).c_str(),
                  r.done ? "COMPLETED" : (r.left_path ? "LEFT PATH" : (r.stuck ? "STUCK" : "TIMEOUT")),
                  (r.left_path || r.stuck) ? r.left_path_along_m : r.distance_m, max_before, max_slab);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
