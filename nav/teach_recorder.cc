#include "nav/teach_recorder.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "nav/angle_math.h"

namespace magnav::nav {
namespace {

// Nodes at exactly k * spacing are created when the travel reaches k * spacing up to this much
// rounding [m], so that a sum of increments landing on 1000.0 m yields the node at 1000.0 m.
constexpr double kNodeSlackMeters = 1e-9;

bool absent_or_valid_distance(double g) { return std::isnan(g) || (std::isfinite(g) && g >= 0); }

// Lateral distance at fraction f between a and b: linear when both are present, otherwise the
// nearer sample's value (which may be absent).
double interpolate_distance(double a, double b, double f) {
  if (std::isfinite(a) && std::isfinite(b)) return a + f * (b - a);
  return f < 0.5 ? a : b;
}

}  // namespace

TeachRecorder::TeachRecorder(double spacing_m, double backwards_tolerance_m)
    : spacing_m_(spacing_m), backwards_tolerance_m_(backwards_tolerance_m) {}

std::optional<std::string> TeachRecorder::add(const TeachSample& in) {
  if (!std::isfinite(in.stamp_s)) return std::string("teach sample: stamp_s is not finite");
  if (!std::isfinite(in.travel_m)) return std::string("teach sample: travel_m is not finite");
  if (!std::isfinite(in.theta_rad)) return std::string("teach sample: theta_rad is not finite");
  if (!std::isfinite(in.x_m) || !std::isfinite(in.y_m)) {
    return std::string("teach sample: x_m/y_m is not finite");
  }
  if (!std::isfinite(in.bz_gauss)) return std::string("teach sample: bz_gauss is not finite");
  if (!std::isfinite(in.theta_y_rad)) {
    return std::string("teach sample: theta_y_rad is not finite");
  }
  if (!absent_or_valid_distance(in.gl_m) || !absent_or_valid_distance(in.gr_m)) {
    return std::string("teach sample: gl_m/gr_m must be >= 0 or NaN (absent)");
  }
  TeachSample s = in;
  if (!has_last_) {
    origin_travel_m_ = s.travel_m;
    RouteNode n;
    n.d_m = 0.0;
    n.theta_rad = wrap_pi(s.theta_rad);
    n.bz_gauss = s.bz_gauss;
    n.theta_y_rad = wrap_pi(s.theta_y_rad);
    n.gl_m = s.gl_m;
    n.gr_m = s.gr_m;
    n.x_m = s.x_m;
    n.y_m = s.y_m;
    nodes_.push_back(n);
    last_ = s;
    has_last_ = true;
    return std::nullopt;
  }
  if (s.stamp_s < last_.stamp_s) {
    std::ostringstream m;
    m << "teach sample: time went backwards from " << last_.stamp_s << " s to " << s.stamp_s
      << " s";
    return m.str();
  }
  // last_.travel_m is the maximum reached so far, so slow creeping back is caught too.
  if (s.travel_m < last_.travel_m - backwards_tolerance_m_) {
    std::ostringstream m;
    m << "teach: the robot drove backwards by " << (last_.travel_m - s.travel_m)
      << " m (tolerance " << backwards_tolerance_m_ << " m); teach only forwards";
    return m.str();
  }
  // Jitter within the tolerance counts as standing still: the travel never decreases.
  if (s.travel_m < last_.travel_m) s.travel_m = last_.travel_m;

  const double d0 = last_.travel_m - origin_travel_m_;
  const double d1 = s.travel_m - origin_travel_m_;
  const double span = d1 - d0;
  const double dtheta = heading_difference(s.theta_rad, last_.theta_rad);
  const double dtheta_y = heading_difference(s.theta_y_rad, last_.theta_y_rad);
  for (;;) {
    // d of each node is computed as k * spacing, so spacing errors never accumulate.
    const double target = static_cast<double>(nodes_.size()) * spacing_m_;
    if (target > d1 + kNodeSlackMeters) break;
    const double f = span > 0.0 ? std::clamp((target - d0) / span, 0.0, 1.0) : 1.0;
    RouteNode n;
    n.d_m = target;
    n.theta_rad = wrap_pi(last_.theta_rad + f * dtheta);
    n.bz_gauss = last_.bz_gauss + f * (s.bz_gauss - last_.bz_gauss);
    n.theta_y_rad = wrap_pi(last_.theta_y_rad + f * dtheta_y);
    n.gl_m = interpolate_distance(last_.gl_m, s.gl_m, f);
    n.gr_m = interpolate_distance(last_.gr_m, s.gr_m, f);
    n.x_m = last_.x_m + f * (s.x_m - last_.x_m);
    n.y_m = last_.y_m + f * (s.y_m - last_.y_m);
    nodes_.push_back(n);
  }
  last_ = s;
  return std::nullopt;
}

std::size_t TeachRecorder::node_count() const { return nodes_.size(); }

double TeachRecorder::travel_m() const {
  return has_last_ ? last_.travel_m - origin_travel_m_ : 0.0;
}

RouteMap TeachRecorder::finish() const { return RouteMap(nodes_, spacing_m_); }

SensorTeacher::SensorTeacher(const NavOptions& options) : options_(options) {}

std::optional<std::string> SensorTeacher::step(const SensorFrame& frame) {
  if (frame.magnetometer != nullptr) {
    const MagnetometerSample& m = *frame.magnetometer;
    if (!std::isfinite(m.stamp_s) || !std::isfinite(m.bz_gauss) ||
        !std::isfinite(m.theta_y_rad)) {
      return std::string("teach: magnetometer sample is not finite");
    }
    last_mag_ = m;
    have_mag_ = true;
  }
  if (frame.scan != nullptr) {
    const LidarScan& scan = *frame.scan;
    if (scan.ranges_m.size() != scan.valid.size() || scan.ranges_m.empty() ||
        !(scan.angle_increment_rad > 0.0) || !std::isfinite(scan.angle_min_rad)) {
      return std::string("teach: malformed LIDAR scan (empty, size mismatch or bad angles)");
    }
    if (options_.expected_beam_count > 0 &&
        scan.ranges_m.size() != static_cast<std::size_t>(options_.expected_beam_count)) {
      return "teach: scan has " + std::to_string(scan.ranges_m.size()) + " beams, expected " +
             std::to_string(options_.expected_beam_count);
    }
    last_g_ = compute_lateral_distances(scan, options_.lateral);
  }
  if (frame.odometry == nullptr) return std::nullopt;
  const OdometrySample& o = *frame.odometry;
  if (!std::isfinite(o.stamp_s) || !std::isfinite(o.delta_left_m) ||
      !std::isfinite(o.delta_right_m)) {
    return std::string("teach: odometry sample is not finite");
  }
  // Dead reckoning with the nominal wheel base, midpoint heading.
  const double ds = 0.5 * (o.delta_left_m + o.delta_right_m);
  const double dth = (o.delta_right_m - o.delta_left_m) / options_.wheel_base_meters;
  const double mid = pose_.theta_rad + 0.5 * dth;
  Pose2 next = pose_;
  next.x_m += ds * std::cos(mid);
  next.y_m += ds * std::sin(mid);
  next.theta_rad = wrap_pi(pose_.theta_rad + dth);
  const double next_travel = travel_m_ + ds;
  if (!have_mag_) {  // nothing to record yet; the route starts at the first magnetometer sample
    pose_ = next;
    travel_m_ = next_travel;
    return std::nullopt;
  }
  TeachSample s;
  s.stamp_s = o.stamp_s;
  s.travel_m = next_travel;
  s.theta_rad = next.theta_rad;
  s.x_m = next.x_m;
  s.y_m = next.y_m;
  s.bz_gauss = last_mag_.bz_gauss;
  s.theta_y_rad = last_mag_.theta_y_rad;
  s.gl_m = last_g_.left.g_m;
  s.gr_m = last_g_.right.g_m;
  if (auto error = recorder_.add(s)) return error;  // rejected: state unchanged
  pose_ = next;
  travel_m_ = next_travel;
  return std::nullopt;
}

}  // namespace magnav::nav
