#pragma once
// Ray casting against static geometry (segments and circles) through a uniform grid
// (Amanatides-Woo traversal, mailboxing so each item is tested once per ray).
#include <cstdint>
#include <vector>

#include "server/drivers/sim/scenario.h"

namespace magnav::sim {

class RayCaster {
 public:
  RayCaster() = default;
  // `bounds_margin_m` extends the grid beyond the geometry so rays from anywhere near it work.
  RayCaster(std::vector<Segment> segments, std::vector<CircleObstacle> circles, double cell_m,
            const Vec2& lo, const Vec2& hi);

  // Distance along the unit direction `dir` to the nearest hit within max_range, or +inf.
  double cast(const Vec2& origin, const Vec2& dir, double max_range) const;
  // True when any item is within radius of p.
  bool any_within(const Vec2& p, double radius) const;
  std::size_t segment_count() const { return segments_.size(); }
  std::size_t circle_count() const { return circles_.size(); }

 private:
  double test_item(std::uint32_t item, const Vec2& o, const Vec2& d) const;
  std::vector<Segment> segments_;
  std::vector<CircleObstacle> circles_;
  double cell_ = 1.0, inv_cell_ = 1.0;
  Vec2 lo_ = Vec2::Zero();
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_;
  std::vector<std::uint32_t> items_;  // < segments: segment index; else circle index + nseg
  mutable std::vector<std::uint32_t> mailbox_;
  mutable std::uint32_t ray_id_ = 0;
};

// Ray intersections, distance along unit dir d from o, +inf when missed.
double ray_segment(const Vec2& o, const Vec2& d, const Vec2& a, const Vec2& b);
double ray_circle(const Vec2& o, const Vec2& d, const Vec2& c, double r);

}  // namespace magnav::sim
