#pragma once
// The two experiments: `demo` (Table 2: teach, then one repeat per method and seed) and `tour`
// (guided tours with one method). Teach runs execute first, in parallel; then all repeat runs,
// in parallel. Every run is determined by its seed: the report is the same for any thread count.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "nav/options.h"
#include "server/demo/demo_options.h"
#include "server/demo/experiment.h"

namespace magnav::demo {

struct MethodSummary {
  nav::Method method = nav::Method::kDcs;
  bool extension = false;           // not one of the paper's methods
  int runs = 0;
  int evaluated = 0;
  std::array<int, kOutcomeCount> outcomes{};
  ErrorStats lateral;               // pooled over the method's evaluated runs
  ErrorStats along;
  std::array<double, nav::kNavigatorCount> time_share{};      // of driving time, 0..1
  std::array<double, nav::kNavigatorCount> distance_share{};  // of distance driven, 0..1
  double switches_mean = 0.0;
  int switches_min = 0, switches_max = 0;
  int obstacle_stops = 0;
  double min_clearance_m = nav::kNaN;
  int collisions = 0;
  int completed() const { return outcomes[static_cast<int>(Outcome::kCompleted)]; }
};

MethodSummary summarize(nav::Method method, bool extension, const std::vector<const RunResult*>& runs);

struct BatchControl {
  int threads = 0;                  // 0 = all cores
  bool keep_samples = false;        // for CSV / database
  bool progress_tty = false;
  bool quiet = false;               // no progress output at all
};

struct DemoReport {
  std::string scenario;             // as given
  std::string scenario_path;
  std::string scenario_name;        // the file's "name"
  // The paper's Table 2 figures are shown beside ours only on the course they were measured on
  // (kPaperCourse, modelled by config/scenarios/campus.json).
  bool paper_course = true;
  DemoOptions options;
  int repeat_day = 3;               // the day actually used
  int threads = 1;
  std::vector<std::uint64_t> seeds;
  std::vector<std::shared_ptr<const TaughtRoute>> teach;   // per seed
  std::vector<RunResult> runs;      // seed-major, methods in options order (paper, then extension)
  std::vector<MethodSummary> methods;
  std::vector<std::string> errors;  // runs that could not be evaluated
  double wall_time_s = 0.0;
};

inline constexpr const char* kPaperCourse = "campus";

DemoReport run_demo_batch(std::shared_ptr<const sim::Scenario> scenario, const std::string& name,
                          const std::string& path, const nav::NavOptions& nav_options,
                          const DemoOptions& options, const BatchControl& control);

struct TourReport {
  std::string scenario;
  std::string scenario_path;
  TourOptions options;
  int day = 0;                      // the day actually used
  int threads = 1;
  std::shared_ptr<const TaughtRoute> teach;
  std::vector<RunResult> runs;
  MethodSummary summary;
  std::vector<std::string> errors;
  double wall_time_s = 0.0;
};

TourReport run_tour_batch(std::shared_ptr<const sim::Scenario> scenario, const std::string& name,
                          const std::string& path, const nav::NavOptions& nav_options,
                          const TourOptions& options, const BatchControl& control);

// Length of the scenario's desired path [m] (the progress estimate, the suite's course length).
double desired_path_length(const std::shared_ptr<const sim::Scenario>& scenario);

// Parses a method name list; throws std::invalid_argument naming the unknown one.
std::vector<nav::Method> parse_methods(const std::vector<std::string>& names);

}  // namespace magnav::demo
