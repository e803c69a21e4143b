// The localizer inside the whole loop: teach on the simulator (day 0), repeat with the paper's
// method (dcs) on the repeat day, and compare d_t with the true along-track position. Prints
// the figures; asserts loose bounds (the simulator and the scenarios belong to other issues).
// MAGNAV_TRACE=1 prints the error every 5 m of true travel.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "nav/options.h"
#include "server/demo/experiment.h"
#include "server/drivers/sim/scenario.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::nav {
namespace {

struct Figures {
  double p50 = 0, p95 = 0, max = 0, mean = 0;
  double completed_fraction = 0;
  std::string outcome;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

Figures run_scenario(const std::string& name, std::uint64_t seed) {
  const std::string path = sim::resolve_scenario(name, MAGNAV_SOURCE_DIR "/config/scenarios");
  auto scenario = sim::load_scenario_file(path);
  const NavOptions options;
  auto route = std::make_shared<demo::TaughtRoute>(
      demo::teach_route(scenario, options, seed, 7200.0));
  EXPECT_TRUE(route->error.empty()) << route->error;
  demo::RepeatSpec spec;
  spec.scenario = scenario;
  spec.route = route;
  spec.method = Method::kDcs;
  spec.seed = seed;
  spec.sim_seed = demo::repeat_sim_seed(seed);
  spec.day = scenario->repeat_day;
  spec.keep_samples = true;
  const demo::RunResult r = run_repeat(spec, options, demo::EvaluationOptions{});
  // d is in the taught map's units: the teach run's odometric travel, which wheel slip makes
  // longer than the true path (0.3 % on campus with the simulator's traction slip). The true
  // along-track position is true arc length; turn it into map distance with the teach run's own
  // ratio, so that the error is the localizer's and not the map's scale.
  const double map_per_true = route->map && route->true_length_m > 0 ? route->map->length_m() / route->true_length_m : 1.0;
  std::vector<double> err;
  double next_print = 0.0;
  for (const demo::RunSample& s : r.samples) {
    if (std::isfinite(s.along_true_m)) err.push_back(std::abs(s.d_est_m - map_per_true * s.along_true_m));
    if (std::getenv("MAGNAV_TRACE") != nullptr && s.along_true_m >= next_print) {
      next_print = s.along_true_m + 5.0;
      std::printf("trace along %.1f err %+.3f conf %.2f pm %.4f lateral %+.3f winner %d\n",
                  s.along_true_m, s.d_est_m - s.along_true_m, s.confidence, s.pm,
                  s.lateral_error_m, static_cast<int>(s.winner));
    }
  }
  Figures f;
  f.p50 = percentile(err, 0.5);
  f.p95 = percentile(err, 0.95);
  f.max = percentile(err, 1.0);
  f.mean = r.along.mean();
  f.completed_fraction = r.route_length_m > 0 ? r.progress_m / r.route_length_m : 0.0;
  f.outcome = std::string(demo::to_string(r.outcome)) + (r.detail.empty() ? "" : ": " + r.detail);
  std::printf("[figures] %s seed %llu, dcs: along-track |d_t - true (map units, x%.5f)| p50 %.3f m, p95 %.3f m, "
              "max %.3f m over %zu samples; outcome %s, %.0f %% of %.0f m\n",
              name.c_str(), static_cast<unsigned long long>(seed), map_per_true, f.p50, f.p95, f.max,
              err.size(), f.outcome.c_str(), 100.0 * f.completed_fraction, r.route_length_m);
  return f;
}

TEST(LocalizerInTheLoop, SmallScenario) {
  const Figures f = run_scenario("small", 1);
  EXPECT_LE(f.p95, 0.5);
}

TEST(LocalizerInTheLoop, CampusScenario) {
  const Figures f = run_scenario("campus", 1);
  EXPECT_LE(f.p95, 0.5);
}

}  // namespace
}  // namespace magnav::nav
