#pragma once
// Internal to the simulator (simulator_*.cc only): the state of one simulated run and the
// phases of a control cycle. The public contract is simulator.h. The members are grouped by the
// file that owns them: the world's static geometry (simulator_world.cc), the people and
// vehicles (simulator_traffic.cc), the drive train and odometry (simulator_drive.cc), the
// magnetometer (simulator_magnetometer.cc), the LIDAR (simulator_lidar.cc); the cycle, the
// ground truth and the public methods are in simulator.cc.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "server/drivers/sim/geometry.h"
#include "server/drivers/sim/magnetic_field.h"
#include "server/drivers/sim/ray_caster.h"
#include "server/drivers/sim/rng.h"
#include "server/drivers/sim/scenario.h"
#include "server/drivers/sim/simulator.h"
#include "server/drivers/sim/terrain.h"

namespace magnav::sim {

inline bool on_day(const std::vector<int>& days, int day) {
  return days.empty() || std::find(days.begin(), days.end(), day) != days.end();
}

struct Pedestrian {
  int group = 0;
  int member = 0;
  bool active = false;
  bool finished = false;  // its walk is over; it stands until the robot is far away
  bool gone = false;
  Vec2 pos = Vec2::Zero();
  double progress_m = 0;       // along its own walk
  double lateral_jitter_m = 0; // fixed per member
  double speed_factor = 1;
  double sway_phase = 0;
  double robot_travel_at_start = 0;
};

struct VehicleState {
  const Vehicle* spec = nullptr;
  bool present = false;
  Box box;
  std::vector<Dipole> dipoles;  // world frame, now
};

// Where the robot (or the teach driver) was last found on a path. Once tracked, the projection
// searches only near it, by index (20 segments back, 40 on) and by arc length
// (kTrackWindowMeters either way), so that neither a path passing near itself nor the extension
// of its last segment across an earlier stretch makes the projection jump (a teach run once ended
// at 198 m of a 671 m course where that extension crossed the path).
struct PathTrack {
  std::size_t segment = 0;
  double s = 0;
  bool tracked = false;
};
inline constexpr double kTrackWindowMeters = 5.0;
PathLine::Projection track(const PathLine& line, const Vec2& p, PathTrack* state);

// "%.*f" of v.
std::string fixed(double v, int decimals);

struct Simulator::Impl {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kWhiteKentReflectivity = 0.9;  // the datasheet's range reference
  static constexpr double kEdgeAbs = 0.05, kEdgeRel = 0.02;  // a depth edge between two beams [m, share]
  static constexpr double kSlopeRel = 0.2;                   // neighbours on one surface (incidence)
  static constexpr double kMaxTanIncidence = 11.43;          // tan 85 deg

  std::shared_ptr<const Scenario> sc;
  SimOptions opt;
  const DaySpec* day = nullptr;
  PathLine desired;
  RayCaster static_geometry;                     // solid surfaces
  RayCaster hedge_geometry, glass_geometry, dark_geometry;  // surface effects (Materials)
  std::vector<Box> bicycles;
  DipoleField static_field;
  Vec3 earth_gauss;
  double earth_azimuth = 0;  // of the undisturbed horizontal field: the compass's declination fix

  // Robot (true).
  nav::Pose2 pose;
  double wheel_rate_l = 0, wheel_rate_r = 0;  // rad/s
  double set_l = 0, set_r = 0;                // the motor controller's slewed set-points [rad/s]
  std::vector<std::pair<double, double>> command_fifo;  // wheel set-points in transit (latency)
  std::size_t fifo_head = 0;
  double enc_angle_l = 0, enc_angle_r = 0;    // wheel rotation since start [rad]
  std::int64_t ticks_l = 0, ticks_r = 0;      // reported at the last cycle
  double true_travel = 0;
  bool collided = false;

  double t = 0;
  double period = 0.025;
  int substeps = 5;
  double next_mag_t = 0, next_scan_t = 0;
  double heading_drift = 0, last_mag_t = 0;
  double motor_current_l = 0, motor_current_r = 0;  // [A], last physics substep
  double run_temperature_k = 0;                     // this run's ambient offset from calibration
  double body_v = 0, body_omega = 0;                // true, last substep (motion skew)
  // Terrain: the robot's attitude now, its forward speed one cycle ago (acceleration for the
  // accelerometer), the accelerometer's filtered tilt estimate (the compass's levelling).
  Terrain terrain;
  Attitude attitude;
  double last_cycle_v = 0, accel_fwd = 0;
  double tilt_est_pitch = 0, tilt_est_roll = 0, last_tilt_t = 0;
  bool tilt_est_init = false;
  std::vector<int> terrain_near;

  Rng rng_wheels, rng_mag, rng_lidar, rng_peds, rng_surface;
  std::vector<Pedestrian> peds;
  std::vector<VehicleState> vehicles;

  // Along-path tracking of the robot on the desired path (pedestrian triggers).
  PathTrack desired_track;
  double robot_along_desired = 0;
  // Reference (taught) trajectory.
  PathLine reference;
  PathTrack ref_track;
  double ref_along = nav::kNaN, ref_lateral = nav::kNaN;

  nav::OdometrySample odo;
  nav::MagnetometerSample mag;
  nav::LidarScan scan;
  drivers::GroundTruth truth;
  std::vector<double> beam_cos, beam_sin;
  std::vector<std::uint8_t> beam_usable;
  // LIDAR work buffers (simulator_lidar.cc).
  std::vector<double> fan_best, fan_left, fan_right, fan_hedge, fan_glass, fan_dark, fan_geo, fan_sigma,
      skew_tmp, skew_f;
  std::vector<std::uint8_t> fan_lost, lost_tmp;
  std::vector<Vec2> fan_dirs, off_dirs;
  std::vector<Vec2> half_dirs;  // centres and footprint edges as one fan of half steps
  std::vector<double> half_z;
  std::vector<Segment> dyn_segments;
  std::vector<CircleObstacle> dyn_circles;
  int first_usable = 0, last_usable = -1;  // the usable beams are one contiguous run

  Impl(std::shared_ptr<const Scenario> s, const SimOptions& o);
  nav::Pose2 start_pose() const;
  bool cycle(const nav::Command& cmd, nav::SensorFrame* frame);
  void fill_truth();
  // A scenario fault silences this sensor now (the sample is still drawn, so that the random
  // streams of the other sensors do not depend on the fault).
  bool silenced(SensorOutage::Sensor sensor) const;

  // World geometry (simulator_world.cc).
  void build_geometry();
  void facade_columns(const std::vector<Vec2>& b, std::size_t building, std::vector<Segment>* out) const;
  bool faces_the_path(const Vec2& p, const Vec2& q, const Vec2& n) const;
  static bool has_items(const RayCaster& c) { return c.segment_count() + c.circle_count() > 0; }

  // People and vehicles (simulator_traffic.cc).
  void update_vehicles();
  void update_pedestrians(double dt);
  Vec2 path_normal(const Pedestrian& p, const PedestrianGroup& g) const;
  double walk_s(const Pedestrian& p, const PedestrianGroup& g) const;
  Vec2 nominal(const Pedestrian& p, const PedestrianGroup& g, const Vec2& rp, const Vec2& rfwd,
               const Vec2& rleft) const;

  // Drive train, terrain attitude and odometry (simulator_drive.cc).
  void update_attitude();
  void slip_at(const Vec2& p, double* sl, double* sr) const;
  static constexpr double kGravity = 9.80665;  // [m/s^2]
  // One physics step's constants for the current command.
  struct DriveStep {
    double h = 0;                       // step [s]
    double target_l = 0, target_r = 0;  // wheel set-points sent now [rad/s]
    double max_dw = 0;                  // slew per step [rad/s]
    int delay_steps = 0;                // actuation latency in steps
    double lag = 1;                     // velocity loop's share per step
    double radius_l = 0, radius_r = 0, base = 0;  // the true geometry [m]
    double load = 0;                    // on a driven wheel [N]
  };
  void integrate(const nav::Command& cmd);
  void drive_substep(const DriveStep& d);
  void stop_on_collision(const nav::Pose2& before);
  void sample_odometry();

  // Magnetometer (simulator_magnetometer.cc).
  Vec3 field_at(const Vec3& p) const;
  void sample_magnetometer();
  void tilted_magnetometer(const Vec3& level, double* phi, double* bz);

  // LIDAR (simulator_lidar.cc).
  // Which realism sources act on a scan.
  struct ScanEffects {
    bool footprint = false, incidence = false, skew = false, hedge = false, glass = false, dark = false;
    bool any() const { return footprint || incidence || skew || hedge || glass || dark; }
  };
  void sample_scan();
  Vec2 beam_direction(std::size_t i, double c, double s) const;
  void collect_moving_things(const Vec2& o);
  ScanEffects scan_effects() const;
  void ensure_effect_buffers();
  bool shared_edges(const ScanEffects& fx) const;
  void cast_centres_and_edges(const Vec2& o);
  void cast_effect_fans(const Vec2& o, const ScanEffects& fx, bool edges_done);
  void combine_returns(const ScanEffects& fx, double* out);
  void footprint_incidence(bool footprint, double* out);
  void add_range_noise(bool effects, bool losses);  // losses: fan_lost may hold any
  void ground_strikes(const Vec2& o, int lo, int hi);
  void cast_solid(const Vec2& o, double offset, double* z, int hi);
  void skew_buffer(const double* zs, double* z, double beam_dt, const std::uint8_t* ls, std::uint8_t* lost);
  double surface_return(int i, double r, Rng* rs);
  // tan of the incidence angle at beam i from the range profile: |dr/da| / r (central
  // difference over neighbours on the same surface, one-sided at an edge, 0 when alone),
  // capped at 85 deg. (Here, to be inlined into the per-beam loops.)
  double tan_incidence(const double* z, int i) const {
    const double r = z[i];
    if (!std::isfinite(r)) return 0.0;
    // (A +inf neighbour fails the comparison.)
    const double tol = kSlopeRel * r;
    const double zl = i > first_usable ? z[i - 1] : kInf, zr = i < last_usable ? z[i + 1] : kInf;
    const bool l = std::abs(zl - r) < tol, rr = std::abs(zr - r) < tol;
    double diff;
    if (l && rr) diff = 0.5 * (zr - zl);
    else if (rr) diff = zr - r;
    else if (l) diff = r - zl;
    else return 0.0;
    return std::min(std::abs(diff) / (r * scan.angle_increment_rad), kMaxTanIncidence);
  }
  // The range noise's sigma at a return r on a surface inclined by atan(tan_inc): the
  // datasheet's sigma with the footprint's spread in depth, r * divergence * tan(incidence) /
  // sqrt 12 (uniform over the footprint; footprint_k = divergence / sqrt 12), added in
  // quadrature.
  double incidence_sigma(double r, double tan_inc, double footprint_k) const {
    const LidarSpec& L = sc->lidar;
    const double base = r <= L.near_limit_m ? L.noise_sigma_near_m : L.noise_sigma_far_m;
    if (!std::isfinite(r)) return base;
    const double spread = r * footprint_k * tan_inc;
    return std::sqrt(base * base + spread * spread);
  }
};

}  // namespace magnav::sim
