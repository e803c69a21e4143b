// The ingest phases of NavigationCore::step(): odometry, magnetometer and the scan checked and
// taken in, the lateral measurement and the obstacle box on a new scan, the obstacle state.
#include <algorithm>
#include <cmath>

#include "nav/angle_math.h"
#include "nav/navigation_core.h"
#include "nav/navigation_core_cycle.h"

namespace magnav::nav {

using core_detail::finite_sample;

// Ingest every valid sample; an invalid one is dropped and stops this cycle.
void NavigationCore::ingest_odometry(const OdometrySample& o, Cycle& c) {
  if (!finite_sample(o)) {
    c.reject("odometry sample has NaN/inf", false);
  } else if (std::isfinite(odometry_stamp_s_) && o.stamp_s < odometry_stamp_s_) {
    c.reject("odometry stamp went backwards", true);
  } else {
    const double ds = 0.5 * (o.delta_left_m + o.delta_right_m);
    const double dth = (o.delta_right_m - o.delta_left_m) / options_.wheel_base_meters;
    localizer_.predict(ds, dth);
    dynamic_.advance(ds, dth);
    const double heading = localizer_.estimate().theta_rad;
    const double mid = heading - 0.5 * dth;
    pose_.x_m += ds * std::cos(mid);
    pose_.y_m += ds * std::sin(mid);
    pose_.theta_rad = heading;
    odometry_stamp_s_ = o.stamp_s;
  }
}

void NavigationCore::ingest_magnetometer(const MagnetometerSample& m, Cycle& c) {
  if (!finite_sample(m)) {
    c.reject("magnetometer sample has NaN/inf", false);
  } else if (std::isfinite(magnetometer_stamp_s_) && m.stamp_s < magnetometer_stamp_s_) {
    c.reject("magnetometer stamp went backwards", true);
  } else {
    magnetometer_ = m;
    magnetometer_stamp_s_ = m.stamp_s;
    localizer_.update_magnetic(m.bz_gauss, m.theta_y_rad);
    pose_.theta_rad = localizer_.estimate().theta_rad;
  }
}

// Localization and the map node.
void NavigationCore::locate(Cycle& c) const {
  c.est = &localizer_.estimate();
  c.node_index = route_->nearest_index(c.est->d_m);
  c.node = &(*route_)[c.node_index];
}

// The scan checked, then the lateral measurement and the obstacle box on it; true: a new scan.
bool NavigationCore::ingest_scan(const LidarScan& s, Cycle& c) {
  const std::size_t beams = s.ranges_m.size();
  if (beams == 0) {
    c.reject("empty LIDAR scan", false);
  } else if (s.valid.size() != beams) {
    c.reject("LIDAR scan: valid[] and ranges_m[] differ in size", false);
  } else if (options_.expected_beam_count > 0 &&
             beams != static_cast<std::size_t>(options_.expected_beam_count)) {
    c.reject("LIDAR scan: wrong beam count", false);
  } else if (!std::isfinite(s.stamp_s) || !std::isfinite(s.angle_min_rad) ||
             !std::isfinite(s.angle_increment_rad) || !(s.angle_increment_rad > 0.0)) {
    c.reject("LIDAR scan: stamp or angles not finite (or increment <= 0)", false);
  } else if (std::isfinite(lidar_stamp_s_) && s.stamp_s < lidar_stamp_s_) {
    c.reject("LIDAR stamp went backwards", true);
  } else {
    // A valid beam with a NaN/inf range is invalid input, not "no return".
    for (std::size_t i = 0; i < beams; ++i) {
      if (s.valid[i] && !std::isfinite(s.ranges_m[i])) {
        c.reject("LIDAR scan: a valid beam has a NaN/inf range", false);
        return false;
      }
    }
    measure_lateral(s, c);
    obstacle_check_ = check_obstacle(s, options_.obstacle);
    lidar_stamp_s_ = s.stamp_s;
    return true;
  }
  return false;
}

void NavigationCore::measure_lateral(const LidarScan& s, const Cycle& c) {
  const LocalizerEstimate& est = *c.est;
  const RouteNode& node = *c.node;
  // method.md §3 in the route frame (nav/README.md): the scan turned by the heading error,
  // so that g_t is measured in the frame the node's g_n was recorded in.
  // In the node frame also laid d_t - d_n back along the path, where g_n was taught.
  const LateralFrame frame_used = options_.lateral.frame;
  const double turn = frame_used != LateralFrame::kRobot
                          ? wrap_pi(est.theta_rad - node.theta_rad)
                          : 0.0;
  const double shift = frame_used == LateralFrame::kNode ? est.d_m - node.d_m : 0.0;
  // Extension dcs_recovery: the windows without the returns that moved in (nav/dynamic_returns.h).
  const bool filter = method_ == Method::kDcsRecovery && options_.dynamic_returns.enabled;
  if (filter) {
    dynamic_.filter(s, options_.lidar_forward_offset_meters, &filtered_scan_);
    telemetry_.dynamic_returns = dynamic_.telemetry();
  } else {
    telemetry_.dynamic_returns = DynamicReturnsTelemetry{};
  }
  lateral_ = compute_lateral_distances(filter ? filtered_scan_ : s, options_.lateral, turn, shift);
  // The windows were laid at the LIDAR origin, f ahead of the axle centre; turned by the
  // heading error the origin sits f sin(turn) to the left of the centre, square to the path.
  // g is the centre's (as g_n, taught with no turn), which the controller steers. A side
  // whose minimum the front edge clips moves by its gain times that (0: not at all).
  const double f = options_.lidar_forward_offset_meters;
  if (std::isfinite(f) && f != 0.0) {
    lateral_.left.g_m += lateral_.left.gain * f * std::sin(lateral_.left.rotation_rad);
    lateral_.right.g_m -= lateral_.right.gain * f * std::sin(lateral_.right.rotation_rad);
  }
}

// Obstacle state: stop while the box holds returns, resume after clear_time_seconds clear.
void NavigationCore::update_obstacle(const Cycle& c) {
  if (!c.new_scan) return;
  if (obstacle_check_.inside) {
    obstacle_ = true;
    obstacle_clear_since_s_ = kNaN;
  } else if (obstacle_) {
    if (!std::isfinite(obstacle_clear_since_s_)) obstacle_clear_since_s_ = lidar_stamp_s_;
    if (lidar_stamp_s_ - obstacle_clear_since_s_ >= options_.obstacle.clear_time_seconds) {
      obstacle_ = false;
      obstacle_clear_since_s_ = kNaN;
    }
  }
}

}  // namespace magnav::nav
