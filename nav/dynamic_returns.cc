#include "nav/dynamic_returns.h"

#include <algorithm>
#include <cmath>

#include "nav/angle_math.h"

namespace magnav::nav {

namespace {

// atan2 to within 1.7e-6 rad (a 2 600th of a 0.25-deg beam): octant reduction and a minimax
// polynomial of atan on [0, 1] (odd, degree 11).
double fast_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double hi = std::max(ax, ay), lo = std::min(ax, ay);
  if (hi == 0.0) return 0.0;
  const double z = lo / hi, z2 = z * z;
  double a = z * (0.99997726 + z2 * (-0.33262347 + z2 * (0.19354346 + z2 * (-0.11643287 +
                   z2 * (0.05265332 + z2 * -0.01172120)))));
  if (ay > ax) a = 0.5 * M_PI - a;
  if (x < 0.0) a = M_PI - a;
  return y < 0.0 ? -a : a;
}

}  // namespace

void DynamicReturnFilter::configure(const DynamicReturnOptions& options,
                                    const LateralWindowOptions& windows, std::size_t beams) {
  options_ = options;
  constexpr double kMargin = 20.0 * M_PI / 180.0;
  min_abs_bearing_rad_ = 0.5 * M_PI - windows.angle_radians - kMargin;
  max_abs_bearing_rad_ = 0.5 * M_PI + kMargin;
  for (Held& h : held_) {
    h.ranges_m.assign(beams, 0.0f);
    h.valid.assign(beams, 0);
  }
  cos_.assign(beams, 0.0);
  sin_.assign(beams, 0.0);
  judged_.assign(beams, 0);
  table_angle_min_rad_ = table_increment_rad_ = kNaN;
  reset();
}

// The per-beam cos/sin and band of this scan geometry (once per geometry, sized at configure).
void DynamicReturnFilter::tabulate(const LidarScan& scan) {
  if (scan.angle_min_rad == table_angle_min_rad_ && scan.angle_increment_rad == table_increment_rad_) {
    return;
  }
  table_angle_min_rad_ = scan.angle_min_rad;
  table_increment_rad_ = scan.angle_increment_rad;
  for (std::size_t i = 0; i < cos_.size(); ++i) {
    const double b = scan.angle_min_rad + static_cast<double>(i) * scan.angle_increment_rad;
    cos_[i] = std::cos(b);
    sin_[i] = std::sin(b);
    const double ab = std::abs(b);
    judged_[i] = ab >= min_abs_bearing_rad_ && ab <= max_abs_bearing_rad_ ? 1 : 0;
  }
}

void DynamicReturnFilter::reset() {
  for (Held& h : held_) h.used = false;
  next_ = 0;
  travel_m_ = 0.0;
  pose_ = Pose2{};
  last_held_travel_m_ = kNaN;
  telemetry_ = DynamicReturnsTelemetry{};
}

void DynamicReturnFilter::advance(double ds_m, double dtheta_rad) {
  if (!std::isfinite(ds_m) || !std::isfinite(dtheta_rad)) return;
  const double mid = pose_.theta_rad + 0.5 * dtheta_rad;
  pose_.x_m += ds_m * std::cos(mid);
  pose_.y_m += ds_m * std::sin(mid);
  pose_.theta_rad = wrap_pi(pose_.theta_rad + dtheta_rad);
  travel_m_ += std::abs(ds_m);
}

const DynamicReturnFilter::Held* DynamicReturnFilter::reference(double min_back_m) const {
  const Held* best = nullptr;
  for (const Held& h : held_) {
    if (!h.used) continue;
    const double back = travel_m_ - h.travel_m;
    if (back < min_back_m || back > options_.max_reference_travel_meters) continue;
    if (best == nullptr || h.travel_m > best->travel_m) best = &h;
  }
  return best;
}

// (x, y): a point in the reference scan's LIDAR frame. True when the reference's beam towards it
// and both neighbours returned more than the margin beyond it.
bool DynamicReturnFilter::seen_through(const Held& ref, double x_m, double y_m) const {
  const double r = std::sqrt(x_m * x_m + y_m * y_m);
  const double j = (fast_atan2(y_m, x_m) - ref.angle_min_rad) / ref.angle_increment_rad;
  const long centre = std::lround(j);
  const long n = static_cast<long>(ref.ranges_m.size());
  if (centre < 1 || centre + 1 >= n) return false;
  for (long k = centre - 1; k <= centre + 1; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (!ref.valid[i] || !(ref.ranges_m[i] > r + options_.see_through_margin_meters)) return false;
  }
  return true;
}

void DynamicReturnFilter::filter(const LidarScan& scan, double lidar_forward_m, LidarScan* out) {
  DynamicReturnsTelemetry& t = telemetry_;
  t = DynamicReturnsTelemetry{};
  t.enabled = true;
  out->ranges_m = scan.ranges_m;
  out->valid = scan.valid;
  out->stamp_s = scan.stamp_s;
  out->angle_min_rad = scan.angle_min_rad;
  out->angle_increment_rad = scan.angle_increment_rad;
  out->range_min_m = scan.range_min_m;
  out->range_max_m = scan.range_max_m;
  // This scan's axle frame to each reference's: both axle poses dead-reckoned, the LIDAR f ahead.
  struct Transform {
    const Held* ref = nullptr;
    double tx = 0.0, ty = 0.0, c = 1.0, s = 0.0;
  };
  std::array<Transform, DynamicReturnOptions::kMaxHeld> refs_to{};
  int refs = 0;
  if (scan.ranges_m.size() == held_[0].ranges_m.size()) {
    for (int k = 1; k <= options_.reference_count; ++k) {
      const Held* ref = reference(k * options_.reference_travel_meters);
      // reference() only moves back as its minimum grows: a repeat is the previous pick.
      if (ref == nullptr || (refs > 0 && refs_to[static_cast<std::size_t>(refs - 1)].ref == ref)) {
        continue;
      }
      Transform& x = refs_to[static_cast<std::size_t>(refs++)];
      x.ref = ref;
      const double dth = wrap_pi(pose_.theta_rad - ref->pose.theta_rad);
      const double c0 = std::cos(ref->pose.theta_rad), s0 = std::sin(ref->pose.theta_rad);
      const double dx = pose_.x_m - ref->pose.x_m, dy = pose_.y_m - ref->pose.y_m;
      x.tx = c0 * dx + s0 * dy;  // this axle in the ref axle frame
      x.ty = -s0 * dx + c0 * dy;
      x.c = std::cos(dth);
      x.s = std::sin(dth);
    }
  }
  if (refs > 0) {
    tabulate(scan);
    t.reference_travel_m = travel_m_ - refs_to[0].ref->travel_m;
    const double f = std::isfinite(lidar_forward_m) ? lidar_forward_m : 0.0;
    for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
      const double r = scan.ranges_m[i];
      if (!scan.valid[i] || !judged_[i] || !(r <= options_.max_check_range_meters)) continue;
      ++t.checked;
      const double px = f + r * cos_[i], py = r * sin_[i];  // this axle frame
      for (int k = 0; k < refs; ++k) {
        const Transform& x = refs_to[static_cast<std::size_t>(k)];
        const double u = x.tx + x.c * px - x.s * py - f, v = x.ty + x.s * px + x.c * py;  // ref LIDAR
        if (seen_through(*x.ref, u, v)) {
          out->valid[i] = 0;
          ++t.moved_in;
          break;
        }
      }
    }
  }
  hold(scan);
}

void DynamicReturnFilter::hold(const LidarScan& scan) {
  if (scan.ranges_m.size() != held_[0].ranges_m.size()) return;
  if (std::isfinite(last_held_travel_m_) &&
      travel_m_ - last_held_travel_m_ < options_.store_spacing_meters) {
    return;
  }
  Held& h = held_[static_cast<std::size_t>(next_)];
  next_ = (next_ + 1) % DynamicReturnOptions::kMaxHeld;
  h.travel_m = travel_m_;
  h.pose = pose_;
  h.angle_min_rad = scan.angle_min_rad;
  h.angle_increment_rad = scan.angle_increment_rad;
  h.ranges_m = scan.ranges_m;  // same size: no allocation
  h.valid = scan.valid;
  h.used = true;
  last_held_travel_m_ = travel_m_;
}

}  // namespace magnav::nav
