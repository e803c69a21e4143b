// The world's static geometry for the LIDAR: one ray caster per surface class, the facade
// columns of framed buildings, the bicycles of the day.
#include <algorithm>
#include <cmath>

#include "server/drivers/sim/simulator_impl.h"

namespace magnav::sim {

void Simulator::Impl::build_geometry() {
  // One caster per surface class (solid, hedge, glass, dark); everything is solid without
  // surface effects.
  std::vector<Segment> segs;
  std::vector<Segment> class_segs[4];
  std::vector<CircleObstacle> class_circles[4];
  const bool surfaces = sc->lidar.surface_effects;
  auto cls = [&](Surface v) { return surfaces ? static_cast<int>(v) : 0; };
  Vec2 lo(kInf, kInf), hi(-kInf, -kInf);
  auto grow = [&](const Vec2& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (std::size_t k = 0; k < sc->walls.size(); ++k) {
    const auto& w = sc->walls[k];
    auto& out = cls(sc->wall_surfaces[k]) == 0 ? segs : class_segs[cls(sc->wall_surfaces[k])];
    for (std::size_t i = 1; i < w.size(); ++i) out.push_back({w[i - 1], w[i]});
  }
  for (std::size_t k = 0; k < sc->buildings.size(); ++k) {
    const auto& b = sc->buildings[k];
    auto& out = cls(sc->building_surfaces[k]) == 0 ? segs : class_segs[cls(sc->building_surfaces[k])];
    for (std::size_t i = 0; i < b.size(); ++i) out.push_back({b[i], b[(i + 1) % b.size()]});
    facade_columns(b, k, &out);
  }
  std::vector<CircleObstacle> solid_circles;
  for (std::size_t k = 0; k < sc->circles.size(); ++k) {
    (cls(sc->circle_surfaces[k]) == 0 ? solid_circles : class_circles[cls(sc->circle_surfaces[k])])
        .push_back(sc->circles[k]);
  }
  for (int c = 1; c < 4; ++c) {
    for (const Segment& q : class_segs[c]) {
      grow(q.a);
      grow(q.b);
    }
  }
  for (const auto& g : sc->bicycle_groups) {
    for (const Box& b : bicycles_on_day(g, opt.day)) {
      bicycles.push_back(b);
      const auto c = box_corners(b);
      for (int i = 0; i < 4; ++i) segs.push_back({c[static_cast<std::size_t>(i)], c[static_cast<std::size_t>((i + 1) % 4)]});
    }
  }
  for (const Segment& q : segs) {
    grow(q.a);
    grow(q.b);
  }
  for (const auto& c : sc->circles) {
    grow(c.center - Vec2::Constant(c.radius_m));
    grow(c.center + Vec2::Constant(c.radius_m));
  }
  for (const Vec2& p : sc->desired_path) grow(p);
  const Vec2 margin = Vec2::Constant(sc->lidar.range_max_m + 5.0);
  static_geometry = RayCaster(std::move(segs), std::move(solid_circles), 3.0, lo - margin, hi + margin);
  RayCaster* const casters[4] = {nullptr, &hedge_geometry, &glass_geometry, &dark_geometry};
  for (int c = 1; c < 4; ++c) {
    if (class_segs[c].empty() && class_circles[c].empty()) continue;
    *casters[c] = RayCaster(std::move(class_segs[c]), std::move(class_circles[c]), 3.0, lo - margin,
                            hi + margin);
  }
}

// The columns of a framed building's facades (FacadeSpec): on each edge, boxes of the
// column width protruding the column depth outwards (away from the polygon's inside), every
// column spacing from an offset drawn per edge; each adds its three exposed faces. Columns
// only where they fit wholly on the edge, one width clear of its corners.
void Simulator::Impl::facade_columns(const std::vector<Vec2>& b, std::size_t building, std::vector<Segment>* out) const {
  const FacadeSpec& f = sc->facades;
  if (!(f.column_spacing_m > 0 && f.column_depth_m > 0) || b.size() < 3) return;
  double area2 = 0;  // twice the signed area: > 0 counter-clockwise
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Vec2& p = b[i];
    const Vec2& q = b[(i + 1) % b.size()];
    area2 += p.x() * q.y() - q.x() * p.y();
  }
  const double outward_sign = area2 > 0 ? 1.0 : -1.0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Vec2& p = b[i];
    const Vec2& q = b[(i + 1) % b.size()];
    const double len = (q - p).norm();
    const double w = f.column_width_m;
    if (len < 3 * w) continue;
    const Vec2 u = (q - p) / len;
    const Vec2 n = outward_sign * Vec2(u.y(), -u.x());  // right of a counter-clockwise edge
    if (!faces_the_path(p, q, n)) continue;
    Rng rng(f.seed ^ (static_cast<std::uint64_t>(building) << 20) ^ static_cast<std::uint64_t>(i),
            stream_id("facade columns"));
    for (double a = w + rng.uniform(0, f.column_spacing_m); a + 2 * w <= len; a += f.column_spacing_m) {
      const Vec2 c0 = p + a * u, c1 = p + (a + w) * u;
      const Vec2 d0 = c0 + f.column_depth_m * n, d1 = c1 + f.column_depth_m * n;
      out->push_back({c0, d0});
      out->push_back({d0, d1});
      out->push_back({d1, c1});
    }
  }
}

// Whether a facade from p to q with outward normal n can be seen from where the robot can be:
// some segment of the desired path comes within range_max (+ the edge's half length + 5 m) of
// the edge's middle and reaches in front of its plane, less 2.5 m (beyond the 2 m at which a
// run counts as having left the path). Columns elsewhere are never the nearest return of any
// beam (a facade hides what is behind its plane), so leaving them out changes no range; it
// saves their cost in every fan.
bool Simulator::Impl::faces_the_path(const Vec2& p, const Vec2& q, const Vec2& n) const {
  const Vec2 mid = 0.5 * (p + q);
  const double reach = sc->lidar.range_max_m + 0.5 * (q - p).norm() + 5.0;
  const auto& path = sc->desired_path;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Vec2& a = path[i];
    const Vec2& b = path[i + 1];
    if (std::max((a - p).dot(n), (b - p).dot(n)) <= -2.5) continue;
    const Vec2 ab = b - a;
    const double l2 = ab.squaredNorm();
    const double f = l2 > 0 ? std::clamp((mid - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    if ((a + f * ab - mid).norm() < reach) return true;
  }
  return false;
}

}  // namespace magnav::sim
