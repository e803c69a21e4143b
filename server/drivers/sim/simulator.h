#pragma once
// The simulated robot and world (issue: Simulator). Contract used by the runtime, the demo and
// the tests; the implementation lives in this folder. Ground truth is available only through
// truth(), which the runtime and the demo use for evaluation and display, never for nav/.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nav/route_map.h"
#include "nav/types.h"
#include "server/drivers/robot_driver.h"

namespace magnav::sim {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Scenario;  // the parsed world + scenario file (scenario.h)

// Loads and validates a scenario file strictly; throws ScenarioError naming the file, the field
// path and, where known, the line.
std::shared_ptr<const Scenario> load_scenario_file(const std::string& path);
std::shared_ptr<const Scenario> parse_scenario_text(const std::string& text,
                                                    const std::string& source);
// "campus" -> <dir>/campus.json; a path (containing '/' or ending in .json) is used as it is.
std::string resolve_scenario(const std::string& name_or_path, const std::string& scenarios_dir);

// Static geometry for drawing (dashboard) in world coordinates.
struct WorldDrawing {
  std::vector<std::vector<std::pair<double, double>>> polylines;  // walls, buildings (closed)
  std::vector<std::array<double, 3>> circles;                     // x, y, radius: trees, poles
  std::vector<std::array<double, 2>> manholes;                    // buried dipoles x, y
  std::vector<std::vector<std::pair<double, double>>> disturbed_areas;
  std::vector<std::pair<double, double>> desired_path;
};

struct SimOptions {
  int day = 0;                 // 0 = teach day; repeat days use their variants
  std::uint64_t seed = 1;
  double control_rate_hz = 40.0;
};

class Simulator : public drivers::RobotDriver {
 public:
  Simulator(std::shared_ptr<const Scenario> scenario, const SimOptions& options);
  ~Simulator() override;

  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame) override;
  double time_s() const override;
  double period_s() const override;
  std::optional<drivers::GroundTruth> truth() const override;
  std::string name() const override { return "sim"; }

  // The taught trajectory (true poses during the teach run, resampled), against which lateral
  // error is measured on repeat days. Set it before a repeat run.
  void set_reference_trajectory(std::vector<nav::Pose2> true_poses);
  // Places the robot (true pose) e.g. at the start of the desired path.
  void reset_pose(const nav::Pose2& true_pose);
  nav::Pose2 start_pose() const;  // first point and direction of the desired path
  WorldDrawing drawing() const;
  const Scenario& scenario() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Drives the desired path as a careful human operator would (pure pursuit on ground truth, with
// a small wobble), for the teach run. Ground truth is allowed here: this is the human.
class TeachDriver {
 public:
  TeachDriver(std::shared_ptr<const Scenario> scenario, std::uint64_t seed);
  ~TeachDriver();
  nav::Command command(const drivers::GroundTruth& truth);
  bool done() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs a whole teach run on `day` 0: the TeachDriver drives, nav::SensorTeacher records.
struct TeachResult {
  nav::RouteMap map;
  std::vector<nav::Pose2> true_trajectory;  // for set_reference_trajectory
  double duration_s = 0;
  std::string error;                         // empty when ok
};
TeachResult run_teach(std::shared_ptr<const Scenario> scenario, const nav::NavOptions& nav_options,
                      std::uint64_t seed, double max_duration_s = 7200.0);

}  // namespace magnav::sim
