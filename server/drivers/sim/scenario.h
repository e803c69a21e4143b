#pragma once
// The parsed world + scenario file (format: config/scenarios/README.md). Loaded once, immutable,
// shared by every Simulator built from it. Units are SI and in the field names; angles are radians
// here (degrees in the file); world frame x east, y north, z up.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "server/drivers/sim/simulator.h"

namespace magnav::sim {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

struct Segment {
  Vec2 a = Vec2::Zero(), b = Vec2::Zero();
};
struct CircleObstacle {
  Vec2 center = Vec2::Zero();
  double radius_m = 0;
};
// An oriented rectangle: bicycles, vehicles. heading_rad is the direction of the length axis.
struct Box {
  Vec2 center = Vec2::Zero();
  double heading_rad = 0, length_m = 0, width_m = 0;
};
// A point magnetic dipole; moment in A·m², world frame.
struct Dipole {
  Vec3 position_m = Vec3::Zero();
  Vec3 moment_am2 = Vec3::Zero();
};

struct BicycleVariant {
  double occupancy = 1.0;         // probability that a slot holds a bicycle
  std::uint64_t seed = 1;         // which slots, jitter
  double setback_m = 0.0;         // whole row shifted along the row's left normal [m]
  double position_jitter_m = 0.0; // per bicycle, perpendicular to the row
  double angle_jitter_rad = 0.0;  // per bicycle
};
struct BicycleGroup {
  std::string name;
  Vec2 from = Vec2::Zero(), to = Vec2::Zero();                  // the row of slots
  double spacing_m = 0.7;
  double length_m = 1.75, width_m = 0.5;
  double angle_rad = M_PI / 2;    // bicycle axis relative to the row direction
  BicycleVariant default_variant;
  std::map<int, BicycleVariant> days;
};

struct Vehicle {
  std::string name;
  std::string kind = "vehicle";
  Box pose;                       // parked pose (the last point of `path` when it moves)
  std::vector<Vec2> path;         // optional: drives along it from start_s, then parks
  double speed_mps = 0;
  double start_s = 0;
  std::vector<int> days;          // empty: every day
  // Magnetics: `dipole_count` dipoles spread along the length at dipole_height_m. Each carries
  // induced_moment_am2 / count along the earth field (world frame, does not turn with the
  // vehicle) plus permanent_moment_am2 / count fixed in the body frame (turns with it).
  double induced_moment_am2 = 0;
  Vec3 permanent_moment_am2 = Vec3::Zero();
  int dipole_count = 1;
  double dipole_height_m = 0.5;
};

struct DisturbedArea {
  std::string name;
  std::vector<Vec2> polygon;
  std::vector<Dipole> dipoles;    // generated, seeded
};

enum class Behaviour { kWalkPast, kCross, kFollow, kAlongside };

struct PedestrianGroup {
  std::string name;
  Behaviour behaviour = Behaviour::kWalkPast;
  int count = 1;
  double speed_mps = 1.2;
  double radius_m = 0.22;
  double spacing_m = 0.9;         // between members (along their direction of walk)
  double start_time_s = -1;       // >= 0: appears at this time ...
  double trigger_along_m = -1;    // ... or when the robot's true along-path position reaches this
  double at_along_m = 0;          // walk_past: start; cross: crossing point; alongside: unused
  double lateral_m = 1.5;         // walk_past lane / alongside offset / cross: start side (+left)
  double distance_m = 30;         // walk_past/cross: how far they walk; follow/alongside: robot
                                  // travel during which they stay
  double gap_m = 1.5;             // follow: distance behind the robot; alongside: ahead of the axle
  bool oncoming = true;           // walk_past: towards the robot (true) or the same way
  double jitter_m = 0.2;          // per-member random lateral offset and sway amplitude
  std::uint64_t seed = 1;
  std::vector<int> days;          // empty: every day
};

struct SlipPatch {
  std::vector<Vec2> polygon;
  double left_slip = 0, right_slip = 0;  // fraction of wheel travel lost [0, 0.5]
};

struct RobotSpec {
  double wheel_base_m = 0.5;            // nominal (what the odometry assumes)
  double wheel_base_error = 0.0;        // true = nominal * (1 + error)
  double wheel_radius_m = 0.1;          // nominal
  int encoder_ticks_per_rev = 4096;
  double left_scale_error = 0.0;        // true radius = nominal * (1 + error)
  double right_scale_error = 0.0;
  double wheel_noise_m_per_sqrt_m = 0.0;// random wheel travel error
  double speed_mps = 0.6;               // teach driving speed
  double max_accel_mps2 = 1.0;          // wheel speed slew (motor controller)
  double length_m = 0.7, width_m = 0.6; // hull, centred on the axle
  double physics_rate_hz = 200;
  std::vector<SlipPatch> slip_patches;
};

struct MagnetometerSpec {
  double rate_hz = 40;
  double bz_noise_gauss = 3e-4;
  double heading_noise_rad = 0.3 * M_PI / 180;
  double bz_bias_gauss = 0;
  double heading_bias_rad = 0;
  // Slowly wandering heading error (thermal drift, motor currents near the sensor): first-order
  // Gauss-Markov with this stationary std and time constant; a new draw every run.
  double heading_drift_sigma_rad = 0;
  double heading_drift_time_constant_s = 120;
  double height_m = 0.3;
  double forward_offset_m = 0;
};

struct LidarSpec {
  double rate_hz = 40;
  int beams = 1081;
  double fov_rad = 270 * M_PI / 180;
  double usable_fov_rad = 180 * M_PI / 180;
  double range_min_m = 0.1, range_max_m = 30;
  double noise_sigma_near_m = 0.01, noise_sigma_far_m = 0.0167, near_limit_m = 10;
  double dropout_probability = 0.0;
  double forward_offset_m = 0;
};

struct DaySpec {
  int day = 0;
  std::string name;
  Vec3 earth_field_offset_gauss = Vec3::Zero();  // slow drift of the ambient field
};

struct Scenario {
  std::string name, description, source;
  std::vector<DaySpec> days;
  int teach_day = 0;
  int repeat_day = 0;

  // Static geometry, every day.
  std::vector<std::vector<Vec2>> walls;      // open polylines
  std::vector<std::vector<Vec2>> buildings;  // closed polygons
  std::vector<CircleObstacle> circles;       // trees, poles (incl. expanded circle rows)
  std::vector<BicycleGroup> bicycle_groups;  // per-day
  std::vector<Vehicle> vehicles;             // per-day, dynamic

  Vec3 earth_field_gauss = Vec3(0, 0.3, -0.35);
  std::vector<Dipole> manholes;              // buried dipoles, listed
  std::vector<DisturbedArea> disturbed_areas;

  std::vector<PedestrianGroup> pedestrians;
  std::vector<Vec2> desired_path;
  RobotSpec robot;
  MagnetometerSpec magnetometer;
  LidarSpec lidar;

  const DaySpec* find_day(int day) const;
};

// Bicycles of a group on a given day (seeded, deterministic).
std::vector<Box> bicycles_on_day(const BicycleGroup& group, int day);

}  // namespace magnav::sim
