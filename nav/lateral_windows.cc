#include "nav/lateral_windows.h"

#include <algorithm>
#include <cmath>

namespace magnav::nav {
namespace {

// Index range [first, last] of the beams whose bearing lies in [lo_rad, hi_rad]; empty when
// first > last. Bearing of beam i: angle_min + i * increment (increment may be negative).
struct BeamRange {
  long first = 0;
  long last = -1;
};

BeamRange beams_between(const LidarScan& scan, double lo_rad, double hi_rad) {
  const long n = static_cast<long>(std::min(scan.ranges_m.size(), scan.valid.size()));
  const double inc = scan.angle_increment_rad;
  if (n == 0 || !std::isfinite(inc) || !std::isfinite(scan.angle_min_rad)) return {};
  if (inc == 0.0) {
    // Every beam has the same bearing.
    if (scan.angle_min_rad >= lo_rad && scan.angle_min_rad <= hi_rad) return {0, n - 1};
    return {};
  }
  // Small slack so that a beam exactly on a window edge (e.g. 90 deg) is not lost to rounding.
  constexpr double kSlack = 1e-9;
  double a = (lo_rad - scan.angle_min_rad) / inc;
  double b = (hi_rad - scan.angle_min_rad) / inc;
  if (a > b) std::swap(a, b);
  const long first = std::max(0L, static_cast<long>(std::ceil(a - kSlack)));
  const long last = std::min(n - 1, static_cast<long>(std::floor(b + kSlack)));
  return {first, last};
}

bool usable(const LidarScan& scan, long i, double* range) {
  if (scan.valid[static_cast<std::size_t>(i)] == 0) return false;
  const double r = scan.ranges_m[static_cast<std::size_t>(i)];
  if (!std::isfinite(r) || r <= 0.0) return false;
  if (scan.range_max_m > 0.0 && r > scan.range_max_m) return false;
  if (r < scan.range_min_m) return false;
  *range = r;
  return true;
}

// The nearest return of one window: its |y|, how many returns the window holds and the beam of
// the minimum (-1: none).
struct WindowMinimum {
  double g_m = kNaN;
  int points = 0;
  long index = -1;
};

// Minimum |y| = r |sin(bearing)| over usable returns with r <= R in the beam range. The sine is
// advanced by rotation (exact start, one multiply-add per beam) instead of one sin() per beam.
WindowMinimum min_lateral(const LidarScan& scan, BeamRange br, double range_limit_m,
                          double rotation_rad) {
  WindowMinimum out;
  if (br.first > br.last) return out;
  const double start = scan.angle_min_rad + static_cast<double>(br.first) * scan.angle_increment_rad +
                       rotation_rad;
  double s = std::sin(start), c = std::cos(start);
  const double ds = std::sin(scan.angle_increment_rad), dc = std::cos(scan.angle_increment_rad);
  double best = kNaN;
  long best_index = -1;
  int count = 0;
  for (long i = br.first; i <= br.last; ++i) {
    double r = 0.0;
    if (usable(scan, i, &r) && r <= range_limit_m) {
      const double y = r * std::abs(s);
      if (count == 0 || y < best) {
        best = y;
        best_index = i;
      }
      ++count;
    }
    const double s2 = s * dc + c * ds;
    c = c * dc - s * ds;
    s = s2;
  }
  out.g_m = best;
  out.points = count;
  out.index = best_index;
  return out;
}

// The same over returns taken into a frame moved forward by shift_m (x' = x + shift_m after the
// turn): the windows laid at a point shift_m behind the LIDAR (ahead of it when negative), with
// the range limit from that point. Membership is tested on x' and y (no atan2): inside both edges
// of the window (cross products) and within R. Which beams can land in it: seen from the LIDAR, a
// window laid behind it (shift > 0) spans [lo, pi] (right: [-pi, hi]), one laid ahead of it
// [0, hi] (right: [lo, 0]). A return at range r differs in bearing from the laid-back point's by
// at most asin(|shift| / r), so the beams within that of [lo, hi] for r >= kNearRange are tested
// in full, and the rest (up to asin(|shift| / range_min) beyond the window, at most the
// half-plane) only where a return is nearer than kNearRange.
WindowMinimum min_lateral_shifted(const LidarScan& scan, bool left, double lo_rad, double hi_rad,
                                  double range_limit_m, double rotation_rad, double shift_m) {
  constexpr double kNearRange = 0.5;  // [m]
  double b0 = 0.0, b1 = 0.0;
  if (left) {
    b0 = shift_m > 0.0 ? lo_rad : 0.0;
    b1 = shift_m > 0.0 ? M_PI : hi_rad;
  } else {
    b0 = shift_m > 0.0 ? -M_PI : lo_rad;
    b1 = shift_m > 0.0 ? hi_rad : 0.0;
  }
  const double spread = std::asin(std::min(1.0, std::abs(shift_m) / kNearRange));
  // Returns nearer than the scanner's minimum range are never usable: beyond asin(|shift| /
  // range_min) of the window nothing can land in it.
  if (scan.range_min_m > std::abs(shift_m)) {
    const double reach = std::asin(std::abs(shift_m) / scan.range_min_m);
    b0 = std::max(b0, lo_rad - reach);
    b1 = std::min(b1, hi_rad + reach);
  }
  const BeamRange all = beams_between(scan, b0 - rotation_rad, b1 - rotation_rad);
  BeamRange core = beams_between(scan, std::max(b0, lo_rad - spread) - rotation_rad,
                                 std::min(b1, hi_rad + spread) - rotation_rad);
  WindowMinimum out;
  if (all.first > all.last) return out;
  if (core.first > core.last) core = {all.first, all.first - 1};
  // The window's edges as unit vectors in the shifted frame; a return on an edge is inside.
  const double cl = std::cos(lo_rad), sl = std::sin(lo_rad);
  const double ch = std::cos(hi_rad), sh = std::sin(hi_rad);
  constexpr double kSlack = 1e-9;  // [m]
  const double limit2 = range_limit_m * range_limit_m;
  double best = kNaN;
  long best_index = -1;
  int count = 0;
  auto consider = [&](long i, double r, double s, double c) {
    const double x = r * c + shift_m;
    const double y = r * s;
    if (x * x + y * y <= limit2 && cl * y - sl * x >= -kSlack && sh * x - ch * y >= -kSlack) {
      const double ay = std::abs(y);
      if (count == 0 || ay < best) {
        best = ay;
        best_index = i;
      }
      ++count;
    }
  };
  // Near returns outside the core range (rare): their own sine and cosine.
  auto near_only = [&](long from, long to) {
    for (long i = from; i <= to; ++i) {
      double r = 0.0;
      if (!(scan.ranges_m[static_cast<std::size_t>(i)] < kNearRange)) continue;  // most beams
      if (usable(scan, i, &r)) {
        const double b = scan.angle_min_rad + static_cast<double>(i) * scan.angle_increment_rad +
                         rotation_rad;
        consider(i, r, std::sin(b), std::cos(b));
      }
    }
  };
  near_only(all.first, std::min(all.last, core.first - 1));
  if (core.first <= core.last) {
    const double start = scan.angle_min_rad +
                         static_cast<double>(core.first) * scan.angle_increment_rad + rotation_rad;
    double s = std::sin(start), c = std::cos(start);
    const double ds = std::sin(scan.angle_increment_rad), dc = std::cos(scan.angle_increment_rad);
    for (long i = core.first; i <= core.last; ++i) {
      double r = 0.0;
      if (usable(scan, i, &r)) consider(i, r, s, c);
      const double s2 = s * dc + c * ds;
      c = c * dc - s * ds;
      s = s2;
    }
  }
  near_only(std::max(all.first, core.last + 1), all.last);
  out.g_m = best;
  out.points = count;
  out.index = best_index;
  return out;
}

// The front-edge correction (LateralWindowOptions::front_edge_correction, nav/README.md): the
// returns on the surface around the minimum at beam `index` (consecutive usable beams within
// front_edge_fit_meters of it, in the frame the window was laid in). The minimum is clipped by the
// front edge (the ray at front_rad) when one of them lies across that ray, nearer the path
// (|y| < g): the surface keeps getting nearer beyond the window. Then its direction u (the
// principal axis of those returns) gives how far g moves per metre of lateral offset of the
// window's apex: k = e_y u_x / (u_x e_y - u_y e_x), e the edge's direction (sin(b) cos(phi) /
// sin(b - phi), both sides alike). The sines and cosines are advanced by the beam increment; a
// minimum farther from the edge's line than the fit distance is not looked at. The walk stops at
// an invalid beam: a dropout between the minimum and the edge leaves the paper's difference.
struct EdgeGain {
  double gain = 1.0;
  bool clipped = false;
};

EdgeGain front_edge_gain(const LidarScan& scan, bool left, double front_rad, long index, double g,
                         double rotation_rad, double shift_m, const LateralWindowOptions& o) {
  EdgeGain out;
  if (!o.front_edge_correction || index < 0 || !std::isfinite(g)) return out;
  const long n = static_cast<long>(std::min(scan.ranges_m.size(), scan.valid.size()));
  const double inc = scan.angle_increment_rad;
  const double b0 = scan.angle_min_rad + static_cast<double>(index) * inc + rotation_rad;
  const double ex = std::cos(front_rad), ey = std::sin(front_rad);
  const double fit2 = o.front_edge_fit_meters * o.front_edge_fit_meters;
  const double s0 = std::sin(b0), c0 = std::cos(b0);
  double r0 = 0.0;
  if (!usable(scan, index, &r0)) return out;
  const double x0 = r0 * c0 + shift_m, y0 = r0 * s0;
  // A return across the edge within the fit distance of the minimum needs the minimum itself
  // within that distance of the edge's line: most minima (abeam on a wall) are not, and cost
  // nothing more.
  if (std::abs(ex * y0 - ey * x0) > o.front_edge_fit_meters) return out;
  const double ds = std::sin(inc), dc = std::cos(inc);
  double sx = x0, sy = y0, sxx = x0 * x0, syy = y0 * y0, sxy = x0 * y0;
  int count = 1;
  for (int dir = -1; dir <= 1; dir += 2) {
    double s = s0, c = c0;
    for (long i = index + dir; i >= 0 && i < n; i += dir) {
      const double s2 = s * dc + dir * c * ds;  // one beam on in this direction
      c = c * dc - dir * s * ds;
      s = s2;
      double r = 0.0;
      if (!usable(scan, i, &r)) break;
      const double x = r * c + shift_m, y = r * s;
      if ((x - x0) * (x - x0) + (y - y0) * (y - y0) > fit2) break;
      const double cross = ex * y - ey * x;  // < 0: clockwise of the edge ray
      if ((left ? cross < 0.0 : cross > 0.0) && std::abs(y) < g) out.clipped = true;
      sx += x;
      sy += y;
      sxx += x * x;
      syy += y * y;
      sxy += x * y;
      ++count;
    }
  }
  if (!out.clipped || count < 3) return out;
  const double mx = sx / count, my = sy / count;
  const double cxx = sxx / count - mx * mx, cyy = syy / count - my * my;
  const double cxy = sxy / count - mx * my;
  const double phi = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
  const double ux = std::cos(phi), uy = std::sin(phi);
  const double k = (ey * ux) / (ux * ey - uy * ex);
  // A clipped minimum has k < 1 (a fit just above it is noise on a wall along the path); a
  // surface along the edge ray (k infinite) or below the minimum gain carries no offset.
  const double k_min = std::max(o.front_edge_min_gain, 1e-3);
  out.gain = std::isfinite(k) && k >= k_min ? std::min(k, 1.0) : 0.0;
  return out;
}

// One side: the window [lo, hi] turned by rot (and laid shift behind the LIDAR). Where that
// carries it past +-90 deg (the part of the field of view the nav config does not require the
// scanner to see: a 180-deg scanner, an occluded rear) and it then holds no return while the
// robot's own window does, that side is measured in the robot frame instead, so a turn or a shift
// alone never reads as "absent". A placed window inside +-90 deg that holds nothing is absent, as
// it is.
LateralDistances::Side measure_side(const LidarScan& scan, const LateralWindowOptions& options,
                                    bool left, double lo, double hi, double rot, double shift) {
  const double half_pi = 0.5 * M_PI;
  LateralDistances::Side out;
  out.rotation_rad = rot;
  out.shift_m = shift;
  WindowMinimum m =
      shift == 0.0
          ? min_lateral(scan, beams_between(scan, lo - rot, hi - rot), options.range_meters, rot)
          : min_lateral_shifted(scan, left, lo, hi, options.range_meters, rot, shift);
  const bool past_view =
      lo - rot < -half_pi - 1e-12 || hi - rot > half_pi + 1e-12 || shift > 0.0;
  if (m.points == 0 && past_view) {
    m = min_lateral(scan, beams_between(scan, lo, hi), options.range_meters, 0.0);
    if (m.points > 0) out.rotation_rad = out.shift_m = 0.0;
  }
  out.g_m = m.g_m;
  out.points = m.points;
  const EdgeGain e = front_edge_gain(scan, left, left ? lo : hi, m.index, out.g_m, out.rotation_rad,
                                     out.shift_m, options);
  out.gain = e.gain;
  out.clipped = e.clipped;
  return out;
}

}  // namespace

LateralDistances compute_lateral_distances(const LidarScan& scan,
                                           const LateralWindowOptions& options,
                                           double rotation_rad, double shift_m) {
  const double half_pi = 0.5 * M_PI;
  const double rot = std::isfinite(rotation_rad) ? rotation_rad : 0.0;
  const double shift = std::isfinite(shift_m) ? shift_m : 0.0;
  const double a = options.angle_radians;
  LateralDistances out;
  out.left = measure_side(scan, options, true, half_pi - a, half_pi, rot, shift);
  out.right = measure_side(scan, options, false, -half_pi, -half_pi + a, rot, shift);
  return out;
}

ObstacleCheck check_obstacle(const LidarScan& scan, const ObstacleOptions& options) {
  ObstacleCheck out;
  // Only beams pointing forward (|bearing| < 90 deg) can hit a box ahead of the origin.
  const BeamRange br = beams_between(scan, -0.5 * M_PI, 0.5 * M_PI);
  if (br.first > br.last) return out;
  const double half_width = 0.5 * options.box_width_meters;
  const double start = scan.angle_min_rad + static_cast<double>(br.first) * scan.angle_increment_rad;
  double s = std::sin(start), c = std::cos(start);
  const double ds = std::sin(scan.angle_increment_rad), dc = std::cos(scan.angle_increment_rad);
  for (long i = br.first; i <= br.last; ++i) {
    double r = 0.0;
    if (usable(scan, i, &r) && r >= options.min_range_meters) {
      const double x = r * c;
      const double y = r * s;
      if (x >= 0.0 && x <= options.box_length_meters && std::abs(y) <= half_width) {
        if (out.points == 0 || x < out.nearest_m) out.nearest_m = x;
        ++out.points;
      }
    }
    const double s2 = s * dc + c * ds;
    c = c * dc - s * ds;
    s = s2;
  }
  out.inside = out.points >= options.min_points;
  return out;
}

}  // namespace magnav::nav
