#include "db/run_types.h"

#include "db/error.h"

namespace magnav::db {

std::string_view to_string(Severity s) {
  switch (s) {
    case Severity::kInfo: return "info";
    case Severity::kWarning: return "warning";
    case Severity::kError: return "error";
    case Severity::kCritical: return "critical";
  }
  return "info";
}

Severity parse_severity(std::string_view text) {
  for (Severity s : {Severity::kInfo, Severity::kWarning, Severity::kError, Severity::kCritical}) {
    if (text == to_string(s)) return s;
  }
  throw DbError(DbErrorCode::kInvalidArgument,
                "severity: expected info, warning, error or critical, got '" +
                    std::string(text.substr(0, 40)) + "'");
}

Sample make_sample(const nav::Telemetry& t, const GroundTruth* truth) {
  Sample s;
  s.t_s = t.stamp_s;
  s.d_m = t.d_m;
  s.node_index = t.node_index;
  s.x_m = t.pose_estimate.x_m;
  s.y_m = t.pose_estimate.y_m;
  s.theta_rad = t.pose_estimate.theta_rad;
  if (truth) {
    s.true_x_m = truth->x_m;
    s.true_y_m = truth->y_m;
    s.lateral_error_m = truth->lateral_error_m;
    s.true_along_m = truth->along_m;
    s.true_theta_rad = truth->theta_rad;
  }
  s.winner = t.winner;
  for (int i = 0; i < nav::kNavigatorCount; ++i) {
    s.priority[static_cast<std::size_t>(i)] = t.navigators[static_cast<std::size_t>(i)].priority;
  }
  s.pm = t.pm;
  s.dgl_m = t.dgl_m;
  s.dgr_m = t.dgr_m;
  s.v_mps = t.command.v_mps;
  s.omega_radps = t.command.omega_radps;
  s.stop = t.stop;
  s.confidence = t.localization_confidence;
  for (std::size_t i = 0; i < nav::kNavigatorCount; ++i) {
    const nav::NavigatorTelemetry& n = t.navigators[i];
    NavigatorSample& o = s.navigators[i];
    o.alpha = n.alpha;
    o.eligible = n.eligible ? 1 : 0;
    o.why_not = n.why_not;
    o.why_not_value = n.why_not_value;
    o.why_not_threshold = n.why_not_threshold;
    o.omega_radps = n.omega_radps;
    o.lateral_offset_m = n.lateral_offset_m;
    o.integral_correction_rad = n.integral_correction_rad;
  }
  s.loc_theta_rad = t.theta_rad;
  s.d_sigma_m = t.d_sigma_m;
  s.odometry_d_m = t.odometry_d_m;
  s.bz_t_gauss = t.evidence.bz_t_gauss;
  s.bz_n_gauss = t.evidence.bz_n_gauss;
  s.gl_t_m = t.evidence.left.g_t_m;
  s.gl_n_m = t.evidence.left.g_n_m;
  s.gr_t_m = t.evidence.right.g_t_m;
  s.gr_n_m = t.evidence.right.g_n_m;
  s.gl_gain = t.evidence.left.gain;
  s.gr_gain = t.evidence.right.gain;
  s.lidar_reliable = t.lidar_reliable ? 1 : 0;
  s.magnetometer_reliable = t.magnetometer_reliable ? 1 : 0;
  s.odometry_age_s = t.evidence.odometry_age_s;
  s.magnetometer_age_s = t.evidence.magnetometer_age_s;
  s.lidar_age_s = t.evidence.lidar_age_s;
  s.obstacle = t.obstacle ? 1 : 0;
  s.obstacle_distance_m = t.obstacle_distance_m;
  s.obstacle_points = t.obstacle_points;
  return s;
}

std::optional<std::string_view> navigator_name(std::uint8_t id) {
  if (id >= nav::kNavigatorCount) return std::nullopt;
  return nav::to_string(static_cast<nav::NavigatorId>(id));
}

std::uint8_t navigator_id(std::string_view name) {
  for (std::uint8_t i = 0; i < nav::kNavigatorCount; ++i) {
    if (name == nav::to_string(static_cast<nav::NavigatorId>(i))) return i;
  }
  return nav::kNoWinner;
}

nav::StopReason stop_reason_from(std::string_view name) {
  for (int i = 0; i < 64; ++i) {
    const auto r = static_cast<nav::StopReason>(i);
    if (nav::to_string(r) == name) return r;
  }
  return nav::StopReason::kNone;
}

nav::IneligibleReason ineligible_reason_from(std::string_view name) {
  for (int i = 0; i < 64; ++i) {
    const auto r = static_cast<nav::IneligibleReason>(i);
    if (nav::to_string(r) == name) return r;
  }
  return nav::IneligibleReason::kNone;
}

}  // namespace magnav::db
