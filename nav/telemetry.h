#pragma once
// Everything NavigationCore::step decided and why, for the server, the database and the
// dashboard. Fixed size: copying it allocates nothing.
#include <array>
#include <cstdint>
#include <string_view>

#include "nav/evidence.h"
#include "nav/options.h"
#include "nav/types.h"

namespace magnav::nav {

enum class NavigatorId : std::uint8_t { kOdometry = 0, kGeometric = 1, kMagnetic = 2, kMnpc = 3 };
inline constexpr int kNavigatorCount = 4;
inline constexpr std::uint8_t kNoWinner = 0xff;

// Which methods a run may use (method.md §6, issue: "Methods selectable per run").
enum class Method : std::uint8_t {
  kDcs = 0,            // the paper's management module: highest priority drives
  kOdometry = 1,       // one navigator always drives (the paper's comparison runs)
  kGeometric = 2,
  kMagnetic = 3,
  kMnpc = 4,
  kDcsHysteresis = 5,  // extension: the paper's rule plus a dwell time against chattering
  kDcsRecovery = 6,    // extension: the paper's rule plus lateral re-acquisition (RecoveryOptions)
};
inline constexpr int kMethodCount = 7;

// What the recovery of `dcs_recovery` decided this cycle (nav/recovery.h).
enum class RecoveryState : std::uint8_t {
  kOff = 0,          // the method does not recover (every paper method, dcs_hysteresis)
  kNotNeeded,        // the paper's LIDAR rule holds (or the LIDAR is stale: nothing to judge)
  kTooFewSamples,    // no side has enough offsets in the window
  kInconsistent,     // a side's offsets spread more than max_spread_meters
  kSidesDisagree,    // the two sides give different offsets (or the other side contradicts)
  kTooFar,           // the offset is beyond max_offset_meters
  kUnreachable,      // drift since the last accepted scan cannot explain the offset
  kActive,           // re-acquired: the LIDAR navigators are eligible with `offset_m`
};

struct RecoveryTelemetry {
  RecoveryState state = RecoveryState::kOff;
  double offset_m = kNaN;        // the candidate offset now (positive: left of the path), from
                                 // kTooFar on; the one the LIDAR navigators steer by when kActive
  double left_m = kNaN;          // each side's median offset in the window, moved to now
  double right_m = kNaN;
  double left_spread_m = kNaN;   // largest distance of a side's sample from its median
  double right_spread_m = kNaN;
  int left_samples = 0;          // samples with an offset in the window, per side
  int right_samples = 0;
  int window_samples = 0;        // samples in the window
  double expected_m = kNaN;      // the last accepted offset moved by the sideways motion since
  double allowed_m = kNaN;       // how far from expected_m drift may have taken the robot
  double lateral_motion_m = 0.0; // dead-reckoned sideways motion relative to the path since start
};

// The compass bias of `dcs_recovery` (nav/compass_bias.h): the last window's verdict.
enum class CompassBiasState : std::uint8_t {
  kOff = 0,     // not estimated (every other method, or compass_bias.enabled false)
  kLearning,    // nothing learned yet: no window full of accepted scans and compass samples
  kHeld,        // this window is not full; the last learned bias is applied
  kIrregular,   // the offsets' line fit is too rough to read a heading from (bias held)
  kTooLarge,    // the window's bias is beyond max_bias_radians (bias held)
  kActive,      // this window's bias was adopted
};

struct CompassBiasTelemetry {
  CompassBiasState state = CompassBiasState::kOff;
  double bias_rad = 0.0;            // applied: theta_y,t - bias_rad is the azimuth steered by
  double learned_bias_rad = kNaN;   // the last adopted window's bias, before fading; NaN: none
  double window_bias_rad = kNaN;    // the last full window's estimate
  double heading_rad = kNaN;        // the robot's mean heading against the path in that window
  double fit_residual_m = kNaN;     // RMS residual of the window's offset line fit
  int samples = 0;                  // window samples with both an offset and a compass innovation
  int window_samples = 0;           // samples in the window
  double travel_since_learned_m = kNaN;  // odometric travel since the bias was last adopted
};

// The moving returns of `dcs_recovery` (nav/dynamic_returns.h), for the last scan.
struct DynamicReturnsTelemetry {
  bool enabled = false;             // the method filters (dcs_recovery with the option on)
  double reference_travel_m = kNaN; // travel back to the nearest scan compared with; NaN: none
  int checked = 0;                  // returns within max_check_range_meters compared
  int moved_in = 0;                 // of them, taken out of the lateral windows
};

// Why a navigator's priority is 0 this cycle. kNone: eligible.
enum class IneligibleReason : std::uint8_t {
  kNone = 0,
  kLidarLeftDifference,   // |gl_n - gl_t| > threshold (value: the difference [m])
  kLidarRightDifference,  // |gr_t - gr_n| > threshold
  kLidarLeftPresence,     // present on one side of the comparison, absent on the other
  kLidarRightPresence,
  kLidarStale,            // no scan within the timeout (value: age [s])
  kMagnetometerPm,        // pm < threshold (value: pm)
  kMagnetometerStale,
  kOdometryStale,
  kNoOffset,              // geometric: both windows absent in map and scan: no lateral info
};

// Why the command is a stop. kNone: driving.
enum class StopReason : std::uint8_t {
  kNone = 0,
  kNoRoute,
  kInvalidRoute,
  kObstacle,
  kOdometryStale,
  kInvalidInput,    // NaN/inf in a sample, wrong beam count, ... (see Telemetry::detail)
  kTimeBackwards,
  kRouteEnd,
  kNoEligibleNavigator,  // single-navigator method whose navigator is ineligible
};

struct NavigatorTelemetry {
  double omega_radps = 0.0;                  // what this navigator proposes
  double alpha = 0.0;                        // its fixed priority constant
  double priority = 0.0;                     // p_i: alpha or 0
  bool eligible = false;
  IneligibleReason why_not = IneligibleReason::kNone;
  double why_not_value = kNaN;               // the offending figure (difference, pm, age; for
                                             // a presence reason see nav/arbiter.h Eligibility)
  double why_not_threshold = kNaN;           // the threshold it was compared with
  std::array<double, 3> deflection{kNaN, kNaN, kNaN};  // e_o, e_l, e_m or e_c (method.md §5)
  double lateral_offset_m = kNaN;            // the lateral offset it used, if any
  double integral_correction_rad = 0.0;      // its integral term (geometric, MNPC; else 0)
  bool recovered = false;  // eligible only through recovery (why_not: the paper's rule's reason)
};

struct Telemetry {
  double stamp_s = kNaN;
  Method method = Method::kDcs;
  Command command;
  StopReason stop = StopReason::kNone;
  std::array<char, 96> detail{};             // human-readable detail of stop/invalid input

  // Localization (method.md §4).
  std::uint32_t node_index = 0;
  double d_m = 0.0;
  double d_sigma_m = kNaN;                   // along-track standard deviation of the filter
  double theta_rad = 0.0;                    // localized heading theta_t
  double localization_confidence = 0.0;      // 0..1, the filter's own
  Pose2 pose_estimate;                       // dead-reckoned, on the teach frame
  double odometry_d_m = 0.0;                 // raw odometric travel since start (for comparison)
  // The localizer's gate (nav/README.md, "Knowing when it does not know"): what the magnetic
  // grid says, and why d_m did or did not take it in the last magnetic update.
  double grid_d_m = kNaN;                    // the grid's posterior mean
  double grid_sigma_m = kNaN;                // its std
  double peak_mass = kNaN;                   // posterior mass in the peak (0..1)
  double innovation_sigmas = kNaN;           // |grid_d - d| / the std the gate allows
  LocalizerGate localizer_gate = LocalizerGate::kNoUpdate;
  // Odometry first (nav/README.md): the windowed evidence for the grid's track over odometry
  // alone's that decides whether d is the grid's (gate != odometry_first) or odometry alone's.
  double odometry_first_log_ratio = kNaN;

  // Evidence (method.md §6): what the core compared this cycle, as the arbiter and the
  // navigators saw it (nav/evidence.h).
  Evidence evidence;
  // The arbiter's reading of it.
  double pm = kNaN;                          // 1 - |bz_n - bz_t| / bmax
  double dgl_m = kNaN;                       // |gl_n - gl_t|
  double dgr_m = kNaN;                       // |gr_t - gr_n|
  bool lidar_reliable = false;               // fresh and within the thresholds
  bool magnetometer_reliable = false;        // fresh and pm >= threshold

  std::array<NavigatorTelemetry, kNavigatorCount> navigators{};
  std::uint8_t winner = kNoWinner;           // NavigatorId of the navigator driving, or kNoWinner

  // Obstacle stop.
  bool obstacle = false;
  double obstacle_distance_m = kNaN;         // nearest return inside the box
  int obstacle_points = 0;

  bool done = false;                          // reached the end of the route

  // Control law (nav/README.md): the curvature feed-forward every navigator's omega includes.
  double path_turn_rate_radps = 0.0;

  // Extension `dcs_recovery` (nav/recovery.h); state kOff for every other method.
  RecoveryTelemetry recovery;
  CompassBiasTelemetry compass_bias;
  DynamicReturnsTelemetry dynamic_returns;
};

std::string_view to_string(NavigatorId id);
std::string_view to_string(Method m);
std::string_view to_string(IneligibleReason r);
std::string_view to_string(StopReason r);
std::string_view to_string(LocalizerGate g);  // "no_update", "accepted", ...
std::string_view to_string(RecoveryState s);
std::string_view to_string(CompassBiasState s);
// Parses "dcs", "odometry", "geometric", "magnetic", "mnpc", "dcs_hysteresis", "dcs_recovery".
bool parse_method(std::string_view text, Method* out);
std::string_view to_string(LateralFrame f);  // "robot", "route", "node" (nav.lateral_window.frame)
bool parse_lateral_frame(std::string_view text, LateralFrame* out);

}  // namespace magnav::nav
