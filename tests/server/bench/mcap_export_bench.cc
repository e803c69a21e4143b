// MCAP export of a campus-sized run (issue 24 target: <= 0.5 s for about 12,000 samples, the
// paper's 750 m course at 10 Hz of stored samples). Prints the time and the file size; never a
// timed test. Every field of every sample is set (the largest JSON a sample makes).
#include <benchmark/benchmark.h>

#include <cmath>

#include "server/api/run_mcap.h"

namespace {

using magnav::api::RunExport;

// A curving route of `nodes` nodes 0.1 m apart.
magnav::nav::RouteMap campus_route(int nodes) {
  std::vector<magnav::nav::RouteNode> route;
  for (int i = 0; i < nodes; ++i) {
    magnav::nav::RouteNode n;
    n.d_m = 0.1 * i;
    n.theta_rad = 0.001 * i;
    n.bz_gauss = 0.35 + 0.05 * std::sin(0.01 * i);
    n.theta_y_rad = 1.2;
    n.gl_m = 2.0 + std::sin(0.02 * i);
    n.gr_m = 3.0;
    n.x_m = 100 * std::cos(0.001 * i);
    n.y_m = 100 * std::sin(0.001 * i);
    route.push_back(n);
  }
  return magnav::nav::RouteMap(route);
}

// Sample i of the run at 10 Hz along the route, every field set.
magnav::db::Sample campus_sample(int i) {
  magnav::db::Sample s;
  const double t = 0.1 * i;
  s.run_id = 1;
  s.seq = i;
  s.t_s = t;
  s.d_m = 0.0625 * i;
  s.node_index = static_cast<std::uint32_t>(i * 0.625);
  s.x_m = 100 * std::cos(0.0000625 * i);
  s.y_m = 100 * std::sin(0.0000625 * i);
  s.theta_rad = 0.1 + 1e-5 * i;
  s.true_x_m = s.x_m + 0.01;
  s.true_y_m = s.y_m - 0.02;
  s.lateral_error_m = 0.021;
  s.winner = static_cast<std::uint8_t>(i % 4);
  s.priority = {1, 2.5, 3.25, 4};
  s.pm = 0.9991234;
  s.dgl_m = 0.0123;
  s.dgr_m = -0.0456;
  s.v_mps = 0.625;
  s.omega_radps = 0.0123456;
  s.confidence = 0.87654;
  s.true_along_m = s.d_m + 0.3;
  for (auto& n : s.navigators) {
    n.alpha = 0.5;
    n.eligible = 1;
    n.why_not_value = 0.123;
    n.why_not_threshold = 0.25;
    n.omega_radps = 0.0111;
    n.lateral_offset_m = 0.0222;
    n.integral_correction_rad = 0.000333;
  }
  s.loc_theta_rad = 0.101;
  s.d_sigma_m = 0.05;
  s.odometry_d_m = s.d_m * 1.003;
  s.bz_t_gauss = 0.351;
  s.bz_n_gauss = 0.352;
  s.gl_t_m = 2.01;
  s.gl_n_m = 2.02;
  s.gr_t_m = 3.01;
  s.gr_n_m = 3.02;
  s.gl_gain = 0.9;
  s.gr_gain = 0.8;
  s.lidar_reliable = 1;
  s.magnetometer_reliable = 1;
  s.odometry_age_s = 0.01;
  s.magnetometer_age_s = 0.02;
  s.lidar_age_s = 0.025;
  s.obstacle = 0;
  s.obstacle_distance_m = 4.5;
  s.obstacle_points = 0;
  s.true_theta_rad = 0.1001;
  return s;
}

RunExport campus_run(int samples, int nodes) {
  RunExport r;
  r.run.id = 1;
  r.run.route_id = 1;
  r.run.version = 1;
  r.run.method = "dcs";
  r.run.scenario = "campus";
  r.run.seed = 1;
  r.run.outcome = "done";
  r.route_name = "campus";
  r.route = campus_route(nodes);
  for (int i = 0; i < samples; ++i) r.samples.push_back(campus_sample(i));
  for (int i = 0; i < 200; ++i) r.transitions.push_back({0.5 * i, 0.03 * i, "mnpc", "geometric", "mnpc ineligible: magnetometer_pm (0.99 vs threshold 0.998)"});
  for (int i = 0; i < 20; ++i) {
    magnav::db::Event e;
    e.t_s = 10.0 * i;
    e.code = "obstacle_stop";
    e.text = "obstacle ahead at 1.2 m";
    r.events.push_back(e);
  }
  return r;
}

void BM_ExportCampusRun(benchmark::State& state) {
  const RunExport run = campus_run(static_cast<int>(state.range(0)), 7500);
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string file = magnav::api::run_to_mcap(run);
    bytes = file.size();
    benchmark::DoNotOptimize(file.data());
  }
  state.counters["samples"] = static_cast<double>(run.samples.size());
  state.counters["file_MB"] = static_cast<double>(bytes) / 1e6;
}
BENCHMARK(BM_ExportCampusRun)->Arg(12000)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
