#pragma once
// Small 2-D helpers shared by the simulator sources.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "server/drivers/sim/scenario.h"

namespace magnav::sim {

inline double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

inline bool point_in_polygon(const Vec2& p, const std::vector<Vec2>& poly) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

inline double polygon_area(const std::vector<Vec2>& poly) {
  double a = 0;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    a += poly[j].x() * poly[i].y() - poly[i].x() * poly[j].y();
  }
  return 0.5 * std::abs(a);
}

inline double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

inline std::array<Vec2, 4> box_corners(const Box& b) {
  const Vec2 u(std::cos(b.heading_rad), std::sin(b.heading_rad));
  const Vec2 n(-u.y(), u.x());
  const Vec2 hl = 0.5 * b.length_m * u;
  const Vec2 hw = 0.5 * b.width_m * n;
  return {b.center + hl + hw, b.center - hl + hw, b.center - hl - hw, b.center + hl - hw};
}

// Distance from p to a box (0 inside).
inline double point_box_distance(const Vec2& p, const Box& b) {
  const Vec2 u(std::cos(b.heading_rad), std::sin(b.heading_rad));
  const Vec2 d = p - b.center;
  const double lx = std::abs(d.dot(u)) - 0.5 * b.length_m;
  const double ly = std::abs(-d.x() * u.y() + d.y() * u.x()) - 0.5 * b.width_m;
  const double ox = std::max(lx, 0.0), oy = std::max(ly, 0.0);
  return std::sqrt(ox * ox + oy * oy);
}

// A polyline with arc-length parameterisation: position, direction, projection.
class PathLine {
 public:
  PathLine() = default;
  explicit PathLine(std::vector<Vec2> points);
  double length() const { return cum_.empty() ? 0.0 : cum_.back(); }
  Vec2 point(double s) const;
  double heading(double s) const;
  Vec2 left_normal(double s) const {
    const double h = heading(s);
    return Vec2(-std::sin(h), std::cos(h));
  }
  // Projection of p onto the path searching segments [first, last] whose arc-length span meets
  // [s_lo, s_hi] (the first segment's span reaches back to -inf and the last one's on to +inf:
  // they extrapolate); returns s, signed lateral offset (+ left) and the segment index.
  struct Projection {
    double s = 0, lateral = 0;
    std::size_t segment = 0;
  };
  Projection project(const Vec2& p, std::size_t first = 0,
                     std::size_t last = static_cast<std::size_t>(-1),
                     double s_lo = -std::numeric_limits<double>::infinity(),
                     double s_hi = std::numeric_limits<double>::infinity()) const;
  std::size_t segment_count() const { return pts_.size() < 2 ? 0 : pts_.size() - 1; }
  const std::vector<Vec2>& points() const { return pts_; }
  std::size_t segment_at(double s) const;

 private:
  std::vector<Vec2> pts_;
  std::vector<double> cum_;
};

}  // namespace magnav::sim
