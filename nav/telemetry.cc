#include "nav/telemetry.h"

namespace magnav::nav {

std::string_view to_string(NavigatorId id) {
  switch (id) {
    case NavigatorId::kOdometry: return "odometry";
    case NavigatorId::kGeometric: return "geometric";
    case NavigatorId::kMagnetic: return "magnetic";
    case NavigatorId::kMnpc: return "mnpc";
  }
  return "unknown";
}

std::string_view to_string(Method m) {
  switch (m) {
    case Method::kDcs: return "dcs";
    case Method::kOdometry: return "odometry";
    case Method::kGeometric: return "geometric";
    case Method::kMagnetic: return "magnetic";
    case Method::kMnpc: return "mnpc";
    case Method::kDcsHysteresis: return "dcs_hysteresis";
    case Method::kDcsRecovery: return "dcs_recovery";
  }
  return "unknown";
}

std::string_view to_string(IneligibleReason r) {
  switch (r) {
    case IneligibleReason::kNone: return "none";
    case IneligibleReason::kLidarLeftDifference: return "lidar_left_difference";
    case IneligibleReason::kLidarRightDifference: return "lidar_right_difference";
    case IneligibleReason::kLidarLeftPresence: return "lidar_left_presence";
    case IneligibleReason::kLidarRightPresence: return "lidar_right_presence";
    case IneligibleReason::kLidarStale: return "lidar_stale";
    case IneligibleReason::kMagnetometerPm: return "magnetometer_pm";
    case IneligibleReason::kMagnetometerStale: return "magnetometer_stale";
    case IneligibleReason::kOdometryStale: return "odometry_stale";
    case IneligibleReason::kNoOffset: return "no_lateral_offset";
  }
  return "unknown";
}

std::string_view to_string(StopReason r) {
  switch (r) {
    case StopReason::kNone: return "none";
    case StopReason::kNoRoute: return "no_route";
    case StopReason::kInvalidRoute: return "invalid_route";
    case StopReason::kObstacle: return "obstacle";
    case StopReason::kOdometryStale: return "odometry_stale";
    case StopReason::kInvalidInput: return "invalid_input";
    case StopReason::kTimeBackwards: return "time_backwards";
    case StopReason::kRouteEnd: return "route_end";
    case StopReason::kNoEligibleNavigator: return "no_eligible_navigator";
  }
  return "unknown";
}

std::string_view to_string(RecoveryState s) {
  switch (s) {
    case RecoveryState::kOff: return "off";
    case RecoveryState::kNotNeeded: return "not_needed";
    case RecoveryState::kTooFewSamples: return "too_few_samples";
    case RecoveryState::kInconsistent: return "inconsistent";
    case RecoveryState::kSidesDisagree: return "sides_disagree";
    case RecoveryState::kTooFar: return "too_far";
    case RecoveryState::kUnreachable: return "unreachable";
    case RecoveryState::kActive: return "active";
  }
  return "unknown";
}

std::string_view to_string(CompassBiasState s) {
  switch (s) {
    case CompassBiasState::kOff: return "off";
    case CompassBiasState::kLearning: return "learning";
    case CompassBiasState::kHeld: return "held";
    case CompassBiasState::kIrregular: return "irregular";
    case CompassBiasState::kTooLarge: return "too_large";
    case CompassBiasState::kActive: return "active";
  }
  return "unknown";
}

bool parse_method(std::string_view text, Method* out) {
  for (Method m : {Method::kDcs, Method::kOdometry, Method::kGeometric, Method::kMagnetic,
                   Method::kMnpc, Method::kDcsHysteresis, Method::kDcsRecovery}) {
    if (text == to_string(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

std::string_view to_string(LocalizerGate g) {
  switch (g) {
    case LocalizerGate::kNoUpdate: return "no_update";
    case LocalizerGate::kAccepted: return "accepted";
    case LocalizerGate::kRateLimited: return "rate_limited";
    case LocalizerGate::kTooWide: return "too_wide";
    case LocalizerGate::kAmbiguous: return "ambiguous";
    case LocalizerGate::kInconsistent: return "inconsistent";
    case LocalizerGate::kUnexplained: return "unexplained";
    case LocalizerGate::kOdometryFirst: return "odometry_first";
  }
  return "unknown";
}

std::string_view to_string(LateralFrame f) {
  switch (f) {
    case LateralFrame::kRobot: return "robot";
    case LateralFrame::kRoute: return "route";
    case LateralFrame::kNode: return "node";
  }
  return "robot";
}

bool parse_lateral_frame(std::string_view text, LateralFrame* out) {
  for (LateralFrame f : {LateralFrame::kRobot, LateralFrame::kRoute, LateralFrame::kNode}) {
    if (text == to_string(f)) {
      *out = f;
      return true;
    }
  }
  return false;
}

}  // namespace magnav::nav
