#pragma once
// Parameters of the headless experiments (`magnav demo`, `magnav tour`), with units in their
// names. Defaults here equal config/demo/demo.json; server/cli/demo.cc reads that file strictly
// (unknown key or value out of range: an error naming the key).
#include <cstdint>
#include <string>
#include <vector>

namespace magnav::demo {

// How one repeat run is judged from ground truth (never from the navigation core's belief).
struct EvaluationOptions {
  // |lateral error| beyond this ends the run as "left_path" [m].
  double left_path_limit_meters = 2.0;
  // The run times out after timeout_factor * (route length / speed) + timeout_margin_seconds of
  // simulated time.
  double timeout_factor = 3.0;
  double timeout_margin_seconds = 120.0;
  // The core saying "route end" counts as completed only when the true along-track position is
  // within this of the end of the taught trajectory; otherwise "ended_short" [m].
  double completion_tolerance_meters = 1.0;
  // No true motion of more than stall_distance_meters for stall_timeout_seconds ends the run as
  // "stalled" (e.g. a single navigator that stops when its sensor is unreliable).
  double stall_timeout_seconds = 60.0;
  double stall_distance_meters = 0.05;
  // Rows of the per-run time series (CSV, database) per simulated second; <= 0 keeps every cycle.
  double sample_rate_hz = 10.0;
  // demo --suite only (the demo section's evaluation; the tour section refuses the key): a seed
  // whose taught trajectory is shorter than this fraction of the course's desired path is
  // reported as a short teach, a warning (the teach driver stopped early and the runs are judged
  // on part of the course; docs/experiments.md 2026-12-18, session 24).
  double min_taught_fraction = 0.95;
};

struct DemoOptions {
  std::string scenario = "campus";
  // The repeat runs are made on this day; -1: the scenario's repeat_day (campus: 3, the paper's
  // "three days after the teach run").
  int repeat_day = -1;
  int seeds = 10;                     // experiments, each: teach + one repeat per method
  std::uint64_t first_seed = 1;
  std::vector<std::string> methods{"dcs", "mnpc", "magnetic", "geometric", "odometry"};
  // Methods beyond the paper, reported separately, never part of the paper's comparison.
  std::vector<std::string> extension_methods{"dcs_hysteresis"};
  double teach_max_duration_seconds = 7200.0;
  EvaluationOptions evaluation;
};

struct TourOptions {
  std::string scenario = "tour";
  int runs = 27;                      // ROBOMEC2013: 27 guided tours
  std::uint64_t first_seed = 1;       // teach seed; run i uses first_seed + 1 + i
  int day = -1;                       // day of the tours (map taught on day 0); -1: the scenario's repeat_day
  std::string method = "dcs_recovery";  // the best on the hold-out suite (docs/experiments.md)
  double teach_max_duration_seconds = 7200.0;
  EvaluationOptions evaluation;
};

struct ExperimentConfig {
  DemoOptions demo;
  TourOptions tour;
  int threads = 0;                    // worker threads; 0 = all cores
};

}  // namespace magnav::demo
