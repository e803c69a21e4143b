#pragma once
// One teach run and repeat runs on a scenario, sim + nav core in a loop (no server), for the
// campus trouble report and the benchmark.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "nav/navigation_core.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::sim::testing {

struct RepeatSample {
  double t_s, along_m, lateral_m, d_m;
  std::uint8_t winner;
  nav::StopReason stop;
  bool lidar_reliable, mag_reliable;
};

struct RepeatResult {
  std::vector<RepeatSample> samples;  // every 10th cycle
  bool done = false, collided = false, left_path = false, stuck = false;
  double left_path_along_m = NAN;
  double duration_s = 0, stopped_s = 0, distance_m = 0;
  double mean_abs_lateral_m = 0, sd_lateral_m = 0;
  long cycles = 0;
};

inline RepeatResult run_repeat(const std::shared_ptr<const Scenario>& sc, const TeachResult& teach,
                               nav::Method method, std::uint64_t seed, double leave_path_m = 2.5,
                               double max_duration_s = 4000, double start_along_m = 0) {
  const ScenarioInfo info = scenario_info(*sc);
  SimOptions so;
  so.day = info.repeat_day;
  so.seed = seed;
  Simulator sim(sc, so);
  sim.set_reference_trajectory(teach.true_trajectory);
  sim.reset_pose(sim.start_pose());
  nav::NavigationCore core{nav::NavOptions{}};
  core.set_route(std::make_shared<nav::RouteMap>(teach.map));
  core.set_method(method);
  if (start_along_m > 0) {
    // Start on the taught trajectory at that true along-track position; the core is told the
    // matching map distance (scaled by the odometric/true length ratio) and the map's heading.
    std::size_t k = 0;
    double acc = 0;
    const auto& tr = teach.true_trajectory;
    while (k + 1 < tr.size() && acc < start_along_m) {
      acc += std::hypot(tr[k + 1].x_m - tr[k].x_m, tr[k + 1].y_m - tr[k].y_m);
      ++k;
    }
    sim.reset_pose(tr[k]);
    const double d0 = acc * teach.map.length_m() / std::max(1.0, acc + [&] {
      double rest = 0;
      for (std::size_t j = k; j + 1 < tr.size(); ++j)
        rest += std::hypot(tr[j + 1].x_m - tr[j].x_m, tr[j + 1].y_m - tr[j].y_m);
      return rest;
    }());
    core.start(sim.time_s(), d0, teach.map.nearest(d0).theta_rad);
  }
  nav::SensorFrame frame;
  nav::Command cmd;
  RepeatResult r;
  double sum = 0, sum2 = 0;
  long n = 0;
  double stopped_run_s = 0;
  while (sim.time_s() < max_duration_s) {
    sim.cycle(cmd, &frame);
    const nav::Telemetry& tel = core.step(frame);
    cmd = tel.command;
    const auto truth = *sim.truth();
    ++r.cycles;
    if (cmd.v_mps == 0) {
      r.stopped_s += sim.period_s();
      stopped_run_s += sim.period_s();
    } else {
      stopped_run_s = 0;
    }
    if (stopped_run_s > 120.0) {  // stopped in front of something for two minutes: stuck
      r.stuck = true;
      r.left_path_along_m = truth.along_m;
      break;
    }
    sum += std::abs(truth.lateral_error_m);
    sum2 += truth.lateral_error_m * truth.lateral_error_m;
    ++n;
    if (r.cycles % 10 == 0) {
      r.samples.push_back({truth.stamp_s, truth.along_m, truth.lateral_error_m, tel.d_m, tel.winner,
                           tel.stop, tel.lidar_reliable, tel.magnetometer_reliable});
    }
    if (truth.collided) r.collided = true;
    if (std::abs(truth.lateral_error_m) > leave_path_m || r.collided) {
      r.left_path = true;
      r.left_path_along_m = truth.along_m;
      break;
    }
    if (tel.done) {
      r.done = true;
      break;
    }
    r.distance_m = truth.along_m;
  }
  r.duration_s = sim.time_s();
  r.mean_abs_lateral_m = n ? sum / n : 0;
  const double mean2 = n ? sum2 / n : 0;
  r.sd_lateral_m = std::sqrt(std::max(0.0, mean2 - r.mean_abs_lateral_m * r.mean_abs_lateral_m));
  return r;
}

}  // namespace magnav::sim::testing
