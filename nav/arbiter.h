#pragma once
// method.md §6 (paper eqs. 5-6): reliability of each navigator's readings and the management
// module's choice. Pure functions of one snapshot, so that every combination can be tested.
#include <array>
#include <cstdint>

#include "nav/evidence.h"
#include "nav/options.h"
#include "nav/telemetry.h"
#include "nav/types.h"

namespace magnav::nav {

struct Eligibility {
  bool eligible = false;
  IneligibleReason why_not = IneligibleReason::kNone;
  double value = kNaN;      // the offending figure (difference [m], pm, age [s]); for a
                            // kLidar*Presence reason the present distance [m], or with
                            // absent_window_is_beyond_range the lower bound of the difference
                            // [m]
  double threshold = kNaN;  // what it was compared with
};

struct ArbiterAssessment {
  std::array<Eligibility, kNavigatorCount> navigators{};  // indexed by NavigatorId
  std::array<double, kNavigatorCount> alpha{};
  std::array<double, kNavigatorCount> priority{};         // p_i = alpha_i or 0
  bool lidar_fresh = false, lidar_reliable = false;
  bool magnetometer_fresh = false, magnetometer_reliable = false;
  bool odometry_fresh = false;
  double dgl_m = kNaN;  // |gl_n - gl_t|, NaN when either is absent
  double dgr_m = kNaN;  // |gr_t - gr_n|
  double pm = kNaN;     // 1 - |bz_n - bz_t| / bmax
};

// Eligibility of every navigator per method.md §6, plus the stale-sensor rule: a sensor older
// than its timeout makes the navigators that use it ineligible (the geometric and odometry
// navigators use the encoders through theta_t). Ages: NaN or +inf = never received.
// absent_min_lateral_m: the least lateral distance an object beyond the window radius can have
// inside the window, R cos(alpha) (a return at the window's front edge, 90 deg - alpha); used
// only with ArbiterOptions::absent_window_is_beyond_range (NaN: that option falls back to the
// paper's rule).
ArbiterAssessment assess(const Evidence& e, const ArbiterOptions& options,
                         double absent_min_lateral_m = kNaN);

// The paper's management module: the eligible navigator with the highest priority, or
// kNoWinner when none is eligible.
std::uint8_t highest_priority(const ArbiterAssessment& a);

// Extension `dcs_hysteresis`: keeps `current` while it stays eligible unless a higher-priority
// navigator has been eligible without a break for dwell_s (eligible_for_s[i]: how long navigator
// i has been continuously eligible, 0 when not). A navigator that drops out is replaced at once
// by the best eligible one: nothing drives on readings judged unreliable.
std::uint8_t hysteresis_winner(const ArbiterAssessment& a, std::uint8_t current,
                               const std::array<double, kNavigatorCount>& eligible_for_s,
                               double dwell_s);

}  // namespace magnav::nav
