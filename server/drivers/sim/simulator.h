#pragma once
// The simulated robot and world (issue: Simulator). Contract used by the runtime, the demo and
// the tests; the implementation lives in this folder. Ground truth is available only through
// truth(), which the runtime and the demo use for evaluation and display, never for nav/.
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "nav/options.h"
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

// What the server and the demo need to know about a loaded scenario without including scenario.h.
struct ScenarioInfo {
  std::string name, description, source;
  int teach_day = 0;
  int repeat_day = 0;                     // the day the scenario's repeat runs are meant for
  std::vector<int> days;                  // every declared day
  double desired_path_length_m = 0;
  double wheel_base_meters = 0.5;         // nominal; must equal nav.wheel_base_meters
  double lidar_forward_offset_meters = 0; // must equal nav.lidar_forward_offset_meters
  int lidar_beams = 1081;
  double lidar_fov_rad = 1.5 * M_PI;      // where the beams are
  double lidar_usable_fov_rad = M_PI;     // the front part that is not masked by the armour
  double lidar_range_max_m = 30;
  double speed_mps = 0.6;                 // teach speed
};
ScenarioInfo scenario_info(const Scenario& scenario);

// Whether the scenario's robot fits the navigation options: the nominal wheel base, the LIDAR's
// forward offset and beam count must equal nav's, and the side windows (+-90 deg, R) must lie
// within the LIDAR's usable field of view and range. The message names both keys and values.
std::optional<std::string> check_against_nav(const ScenarioInfo& scenario, const nav::NavOptions& nav);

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
  // The true magnetic field [G] (x east, y north, z up) at a world point now, vehicles included.
  // Evaluation and tests only.
  std::array<double, 3> field_gauss(double x_m, double y_m, double z_m) const;
  int day() const;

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
  // Progress along the desired path at the last command [m].
  double progress_m() const;
  // What the operator is waiting for (a person or a vehicle in the way ahead), with where and
  // since when; empty while driving.
  std::string waiting_for() const;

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
