#pragma once
// What a run stores: samples (decimated telemetry), arbitration transitions, events.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "nav/telemetry.h"

namespace magnav::db {

enum class Severity : std::uint8_t { kInfo, kWarning, kError, kCritical };
std::string_view to_string(Severity s);
// "info", "warning", "error", "critical"; DbError(kInvalidArgument) otherwise.
Severity parse_severity(std::string_view text);

// Ground truth that only a simulator knows; absent on a real robot.
struct GroundTruth {
  double x_m = nav::kNaN;
  double y_m = nav::kNaN;
  double lateral_error_m = nav::kNaN;  // signed distance from the desired path [m]
  double along_m = nav::kNaN;          // true along-track position on the taught route [m]
  double theta_rad = nav::kNaN;        // true heading [rad] (schema 5)
};

// A yes/no figure that a row does not hold (rows written before schema version 5).
inline constexpr std::uint8_t kFlagUnknown = 0xff;

// What one navigator showed in a cycle besides its priority (nav::NavigatorTelemetry).
struct NavigatorSample {
  double alpha = nav::kNaN;
  std::uint8_t eligible = kFlagUnknown;  // 0, 1, or kFlagUnknown
  nav::IneligibleReason why_not = nav::IneligibleReason::kNone;
  double why_not_value = nav::kNaN, why_not_threshold = nav::kNaN;
  double omega_radps = nav::kNaN;        // what it proposed
  double lateral_offset_m = nav::kNaN;
  double integral_correction_rad = nav::kNaN;
};

// One row of run_samples: the Telemetry fields the dashboard shows, kept at 10 Hz (every
// panel of a live run can be drawn again from the stored samples; the columns are listed once,
// in db/sample_columns.cc). Fixed size, trivially
// copyable (the writer's queue holds these by value). NaN = not known (stored as NULL).
struct Sample {
  std::int64_t run_id = 0;
  std::int64_t seq = 0;                  // 0, 1, 2, ... per run (set by RunRecorder)
  double t_s = nav::kNaN;                // Telemetry::stamp_s (driver clock)
  double d_m = nav::kNaN;                // localized travel distance
  std::uint32_t node_index = 0;
  double x_m = nav::kNaN, y_m = nav::kNaN, theta_rad = nav::kNaN;  // pose estimate
  double true_x_m = nav::kNaN, true_y_m = nav::kNaN, lateral_error_m = nav::kNaN;  // sim only
  std::uint8_t winner = nav::kNoWinner;  // NavigatorId or kNoWinner
  std::array<double, nav::kNavigatorCount> priority{nav::kNaN, nav::kNaN, nav::kNaN, nav::kNaN};
  double pm = nav::kNaN, dgl_m = nav::kNaN, dgr_m = nav::kNaN;
  double v_mps = nav::kNaN, omega_radps = nav::kNaN;
  nav::StopReason stop = nav::StopReason::kNone;
  double confidence = nav::kNaN;         // localization confidence 0..1
  double true_along_m = nav::kNaN;       // true along-track position (sim, replay with truth)
  // Schema version 5: the rest of what the dashboard shows.
  std::array<NavigatorSample, nav::kNavigatorCount> navigators{};
  double loc_theta_rad = nav::kNaN;      // localized heading theta_t (Telemetry::theta_rad)
  double d_sigma_m = nav::kNaN, odometry_d_m = nav::kNaN;
  double bz_t_gauss = nav::kNaN, bz_n_gauss = nav::kNaN;
  double gl_t_m = nav::kNaN, gl_n_m = nav::kNaN, gr_t_m = nav::kNaN, gr_n_m = nav::kNaN;
  double gl_gain = nav::kNaN, gr_gain = nav::kNaN;
  std::uint8_t lidar_reliable = kFlagUnknown, magnetometer_reliable = kFlagUnknown;
  double odometry_age_s = nav::kNaN, magnetometer_age_s = nav::kNaN, lidar_age_s = nav::kNaN;
  std::uint8_t obstacle = kFlagUnknown;
  double obstacle_distance_m = nav::kNaN;
  std::int32_t obstacle_points = -1;     // -1: not recorded
  double true_theta_rad = nav::kNaN;
};

Sample make_sample(const nav::Telemetry& t, const GroundTruth* truth);

// A change of the driving navigator. from/to: NavigatorId or kNoWinner (nobody drives).
struct Transition {
  std::int64_t run_id = 0;
  std::int64_t seq = 0;
  double t_s = nav::kNaN;
  double d_m = nav::kNaN;
  std::uint8_t from = nav::kNoWinner;
  std::uint8_t to = nav::kNoWinner;
  std::string reason;
};

struct Event {
  std::optional<std::int64_t> run_id;  // nullopt: not tied to a run
  double t_s = nav::kNaN;              // driver time when known
  Severity severity = Severity::kInfo;
  std::string code;                    // machine-readable, e.g. "samples_dropped"
  std::string text;                    // human-readable
  std::string created;                 // set by the database on read (ISO-8601 UTC)
};

// Name of a navigator id as stored ("odometry", ..., "mnpc"); nullopt for kNoWinner.
std::optional<std::string_view> navigator_name(std::uint8_t id);
// Inverse of navigator_name; kNoWinner for an unknown or empty name.
std::uint8_t navigator_id(std::string_view name);
nav::StopReason stop_reason_from(std::string_view name);
// Inverse of nav::to_string(IneligibleReason); kNone for an unknown or empty name.
nav::IneligibleReason ineligible_reason_from(std::string_view name);

}  // namespace magnav::db
