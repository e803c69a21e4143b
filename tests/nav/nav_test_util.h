#pragma once
// Builders shared by the nav tests: synthetic scans and routes. Deterministic.
#include <cmath>
#include <memory>
#include <vector>

#include "nav/route_map.h"
#include "nav/types.h"

namespace magnav::nav::testing {

// A UTM-30LX-like scan: 1081 beams over 270 deg, all invalid (no return).
inline LidarScan empty_scan(double stamp_s, int beams = 1081) {
  LidarScan s;
  s.stamp_s = stamp_s;
  s.angle_min_rad = -135.0 * M_PI / 180.0;
  s.angle_increment_rad = 270.0 * M_PI / 180.0 / (beams - 1);
  s.range_min_m = 0.1;
  s.range_max_m = 30.0;
  s.ranges_m.assign(static_cast<std::size_t>(beams), 0.0f);
  s.valid.assign(static_cast<std::size_t>(beams), 0);
  return s;
}

inline double bearing(const LidarScan& s, std::size_t i) {
  return s.angle_min_rad + static_cast<double>(i) * s.angle_increment_rad;
}

// Adds the returns of an infinite straight wall at lateral coordinate y_m (positive: left),
// for every beam that hits it within max_range_m. The wall is parallel to the robot's x axis, or
// to a direction heading_rad clockwise of it (the robot turned heading_rad to the left of the
// wall: a beam at bearing b meets the wall at b + heading_rad in the wall's frame).
inline void add_wall(LidarScan& s, double y_m, double max_range_m = 30.0, double heading_rad = 0.0) {
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    const double sb = std::sin(bearing(s, i) + heading_rad);
    if (std::abs(sb) < 1e-9 || (sb > 0) != (y_m > 0)) continue;
    const double r = y_m / sb;
    if (r > max_range_m) continue;
    if (!s.valid[i] || r < s.ranges_m[i]) {
      s.ranges_m[i] = static_cast<float>(r);
      s.valid[i] = 1;
    }
  }
}

// Adds the returns of a wall segment from (x0, y0) to (x1, y1) in the robot frame: each beam is
// cast from the origin and keeps its nearest hit.
inline void add_segment(LidarScan& s, double x0, double y0, double x1, double y1) {
  const double ex = x1 - x0, ey = y1 - y0;
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    const double dx = std::cos(bearing(s, i)), dy = std::sin(bearing(s, i));
    const double den = dx * ey - dy * ex;  // beam direction x segment direction
    if (std::abs(den) < 1e-12) continue;
    const double r = (x0 * ey - y0 * ex) / den;           // along the beam
    const double u = (x0 * dy - y0 * dx) / den;           // along the segment, 0..1
    if (r <= 0.0 || u < 0.0 || u > 1.0) continue;
    if (!s.valid[i] || r < s.ranges_m[i]) {
      s.ranges_m[i] = static_cast<float>(r);
      s.valid[i] = 1;
    }
  }
}

// Adds a single return at robot-frame point (x, y) on the beam nearest to its bearing.
inline void add_point(LidarScan& s, double x_m, double y_m) {
  const double b = std::atan2(y_m, x_m);
  const long i = std::lround((b - s.angle_min_rad) / s.angle_increment_rad);
  if (i < 0 || i >= static_cast<long>(s.ranges_m.size())) return;
  const double r = std::hypot(x_m, y_m);
  const auto k = static_cast<std::size_t>(i);
  if (!s.valid[k] || r < s.ranges_m[k]) {
    s.ranges_m[k] = static_cast<float>(r);
    s.valid[k] = 1;
  }
}

// A straight route along x with constant heading, uniform field and walls at gl/gr.
inline std::shared_ptr<RouteMap> straight_route(double length_m, double bz_gauss = 0.45,
                                                double theta_y_rad = 0.3, double gl_m = 2.0,
                                                double gr_m = 3.0, double spacing_m = 0.1) {
  std::vector<RouteNode> nodes;
  const auto n = static_cast<std::size_t>(std::llround(length_m / spacing_m)) + 1;
  for (std::size_t i = 0; i < n; ++i) {
    RouteNode node;
    node.d_m = static_cast<double>(i) * spacing_m;
    node.theta_rad = 0.0;
    node.bz_gauss = bz_gauss;
    node.theta_y_rad = theta_y_rad;
    node.gl_m = gl_m;
    node.gr_m = gr_m;
    node.x_m = node.d_m;
    node.y_m = 0.0;
    nodes.push_back(node);
  }
  return std::make_shared<RouteMap>(std::move(nodes), spacing_m);
}

}  // namespace magnav::nav::testing
