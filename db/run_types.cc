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

}  // namespace magnav::db
