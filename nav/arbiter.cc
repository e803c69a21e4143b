#include "nav/arbiter.h"

#include <cmath>

namespace magnav::nav {
namespace {

bool fresh(double age_s, double timeout_s) { return age_s <= timeout_s; }  // NaN: never

constexpr std::size_t idx(NavigatorId id) { return static_cast<std::size_t>(id); }

// One window's comparison: ok, or why not.
Eligibility compare_window(double map_m, double scan_m, double threshold_m,
                           IneligibleReason difference, IneligibleReason presence,
                           bool absent_is_beyond_range, double absent_min_lateral_m) {
  Eligibility e;
  const bool map_present = std::isfinite(map_m);
  const bool scan_present = std::isfinite(scan_m);
  if (map_present && scan_present) {
    const double diff = std::abs(map_m - scan_m);
    if (diff > threshold_m) {
      e.why_not = difference;
      e.value = diff;
      e.threshold = threshold_m;
      return e;
    }
  } else if (map_present != scan_present) {
    const double present = map_present ? map_m : scan_m;
    if (!absent_is_beyond_range || !std::isfinite(absent_min_lateral_m)) {
      // Present on one side of the comparison, absent on the other: counts as a difference
      // larger than the threshold (method.md §6 Decision). Value: the distance that is present.
      e.why_not = presence;
      e.value = present;
      e.threshold = threshold_m;
      return e;
    }
    // Absent = beyond the radius: the difference is at least this bound.
    const double bound = absent_min_lateral_m - present;
    if (bound > threshold_m) {
      e.why_not = presence;
      e.value = bound;
      e.threshold = threshold_m;
      return e;
    }
  }
  e.eligible = true;  // both present and close, or absent on both (reliable, no offset)
  return e;
}

Eligibility stale(IneligibleReason reason, double age_s, double timeout_s) {
  Eligibility e;
  e.why_not = reason;
  e.value = age_s;
  e.threshold = timeout_s;
  return e;
}

Eligibility ok() {
  Eligibility e;
  e.eligible = true;
  return e;
}

}  // namespace

ArbiterAssessment assess(const Evidence& in, const ArbiterOptions& o, double absent_min_lateral_m) {
  ArbiterAssessment a;
  a.alpha[idx(NavigatorId::kOdometry)] = o.alpha_odometry;
  a.alpha[idx(NavigatorId::kGeometric)] = o.alpha_geometric;
  a.alpha[idx(NavigatorId::kMagnetic)] = o.alpha_magnetic;
  a.alpha[idx(NavigatorId::kMnpc)] = o.alpha_mnpc;

  a.odometry_fresh = fresh(in.odometry_age_s, o.odometry_timeout_seconds);
  a.magnetometer_fresh = fresh(in.magnetometer_age_s, o.magnetometer_timeout_seconds);
  a.lidar_fresh = fresh(in.lidar_age_s, o.lidar_timeout_seconds);

  // LIDAR (eq. 5): |gl_n - gl_t| and |gr_t - gr_n| against the threshold.
  const Evidence::Side& l = in.left;
  const Evidence::Side& r = in.right;
  if (std::isfinite(l.g_n_m) && std::isfinite(l.g_t_m)) a.dgl_m = std::abs(l.g_n_m - l.g_t_m);
  if (std::isfinite(r.g_n_m) && std::isfinite(r.g_t_m)) a.dgr_m = std::abs(r.g_t_m - r.g_n_m);
  Eligibility lidar;
  if (!a.lidar_fresh) {
    lidar = stale(IneligibleReason::kLidarStale, in.lidar_age_s, o.lidar_timeout_seconds);
  } else {
    lidar = compare_window(l.g_n_m, l.g_t_m, o.lidar_difference_threshold_meters,
                           IneligibleReason::kLidarLeftDifference,
                           IneligibleReason::kLidarLeftPresence, o.absent_window_is_beyond_range,
                           absent_min_lateral_m);
    if (lidar.eligible) {
      lidar = compare_window(r.g_n_m, r.g_t_m, o.lidar_difference_threshold_meters,
                             IneligibleReason::kLidarRightDifference,
                             IneligibleReason::kLidarRightPresence, o.absent_window_is_beyond_range,
                             absent_min_lateral_m);
    }
  }
  a.lidar_reliable = lidar.eligible;

  // Magnetometer (eq. 6): pm = 1 - |bz_n - bz_t| / bmax against the threshold.
  Eligibility magnet;
  if (std::isfinite(in.bz_n_gauss) && std::isfinite(in.bz_t_gauss)) {
    a.pm = 1.0 - std::abs(in.bz_n_gauss - in.bz_t_gauss) / o.bmax_gauss;
  }
  if (!a.magnetometer_fresh) {
    magnet = stale(IneligibleReason::kMagnetometerStale, in.magnetometer_age_s,
                   o.magnetometer_timeout_seconds);
  } else if (!(a.pm >= o.pm_threshold)) {
    magnet.why_not = IneligibleReason::kMagnetometerPm;
    magnet.value = a.pm;
    magnet.threshold = o.pm_threshold;
  } else {
    magnet = ok();
  }
  a.magnetometer_reliable = magnet.eligible;

  const Eligibility odometry =
      a.odometry_fresh
          ? ok()
          : stale(IneligibleReason::kOdometryStale, in.odometry_age_s, o.odometry_timeout_seconds);

  a.navigators[idx(NavigatorId::kOdometry)] = odometry;
  a.navigators[idx(NavigatorId::kGeometric)] = !odometry.eligible ? odometry : lidar;
  a.navigators[idx(NavigatorId::kMagnetic)] = magnet;
  a.navigators[idx(NavigatorId::kMnpc)] = !magnet.eligible ? magnet : lidar;
  for (std::size_t i = 0; i < kNavigatorCount; ++i) {
    a.priority[i] = a.navigators[i].eligible ? a.alpha[i] : 0.0;
  }
  return a;
}

std::uint8_t highest_priority(const ArbiterAssessment& a) {
  std::uint8_t best = kNoWinner;
  double best_p = 0.0;
  for (std::size_t i = 0; i < kNavigatorCount; ++i) {
    if (a.navigators[i].eligible && a.priority[i] > best_p) {
      best_p = a.priority[i];
      best = static_cast<std::uint8_t>(i);
    }
  }
  return best;
}

std::uint8_t hysteresis_winner(const ArbiterAssessment& a, std::uint8_t current,
                               const std::array<double, kNavigatorCount>& eligible_for_s,
                               double dwell_s) {
  if (current >= kNavigatorCount || !a.navigators[current].eligible) return highest_priority(a);
  std::uint8_t best = current;
  for (std::size_t i = 0; i < kNavigatorCount; ++i) {
    if (a.navigators[i].eligible && a.priority[i] > a.priority[best] &&
        eligible_for_s[i] >= dwell_s) {
      best = static_cast<std::uint8_t>(i);
    }
  }
  return best;
}

}  // namespace magnav::nav
