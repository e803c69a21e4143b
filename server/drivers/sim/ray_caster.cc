#include "server/drivers/sim/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "server/drivers/sim/geometry.h"

namespace magnav::sim {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

double ray_segment(const Vec2& o, const Vec2& d, const Vec2& a, const Vec2& b) {
  const Vec2 e = b - a;
  const double den = d.x() * e.y() - d.y() * e.x();
  if (std::abs(den) < 1e-12) return kInf;
  const Vec2 w = a - o;
  const double t = (w.x() * e.y() - w.y() * e.x()) / den;
  const double u = (w.x() * d.y() - w.y() * d.x()) / den;
  if (t < 0 || u < 0 || u > 1) return kInf;
  return t;
}

double ray_circle(const Vec2& o, const Vec2& d, const Vec2& c, double r) {
  const Vec2 w = o - c;
  const double b = w.dot(d);
  const double cc = w.squaredNorm() - r * r;
  if (cc <= 0) return 0.0;  // origin inside
  const double disc = b * b - cc;
  if (disc < 0) return kInf;
  const double t = -b - std::sqrt(disc);
  return t >= 0 ? t : kInf;
}

RayCaster::RayCaster(std::vector<Segment> segments, std::vector<CircleObstacle> circles,
                     double cell_m, const Vec2& lo, const Vec2& hi)
    : segments_(std::move(segments)), circles_(std::move(circles)), cell_(cell_m),
      inv_cell_(1.0 / cell_m), lo_(lo) {
  nx_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) * inv_cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) * inv_cell_)));
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(nx_) * ny_);
  auto clampx = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - lo_.x()) * inv_cell_)), 0, nx_ - 1);
  };
  auto clampy = [&](double y) {
    return std::clamp(static_cast<int>(std::floor((y - lo_.y()) * inv_cell_)), 0, ny_ - 1);
  };
  const double half = 0.5 * cell_;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment& s = segments_[i];
    const int ix0 = clampx(std::min(s.a.x(), s.b.x())), ix1 = clampx(std::max(s.a.x(), s.b.x()));
    const int iy0 = clampy(std::min(s.a.y(), s.b.y())), iy1 = clampy(std::max(s.a.y(), s.b.y()));
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        // Keep only cells the segment actually passes near (centre within half a diagonal).
        const Vec2 c(lo_.x() + (ix + 0.5) * cell_, lo_.y() + (iy + 0.5) * cell_);
        if (point_segment_distance(c, s.a, s.b) > half * 1.415) continue;
        cells[static_cast<std::size_t>(iy) * nx_ + ix].push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  const auto nseg = static_cast<std::uint32_t>(segments_.size());
  for (std::size_t i = 0; i < circles_.size(); ++i) {
    const CircleObstacle& c = circles_[i];
    for (int iy = clampy(c.center.y() - c.radius_m); iy <= clampy(c.center.y() + c.radius_m); ++iy) {
      for (int ix = clampx(c.center.x() - c.radius_m); ix <= clampx(c.center.x() + c.radius_m); ++ix) {
        cells[static_cast<std::size_t>(iy) * nx_ + ix].push_back(nseg + static_cast<std::uint32_t>(i));
      }
    }
  }
  start_.assign(cells.size() + 1, 0);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    start_[c + 1] = start_[c] + static_cast<std::uint32_t>(cells[c].size());
  }
  items_.reserve(start_.back());
  for (const auto& c : cells) items_.insert(items_.end(), c.begin(), c.end());
  mailbox_.assign(segments_.size() + circles_.size(), 0);
}

double RayCaster::test_item(std::uint32_t item, const Vec2& o, const Vec2& d) const {
  if (item < segments_.size()) return ray_segment(o, d, segments_[item].a, segments_[item].b);
  const CircleObstacle& c = circles_[item - segments_.size()];
  return ray_circle(o, d, c.center, c.radius_m);
}

double RayCaster::cast(const Vec2& origin, const Vec2& dir, double max_range) const {
  if (nx_ == 0 || mailbox_.empty()) return kInf;
  if (++ray_id_ == 0) {
    std::fill(mailbox_.begin(), mailbox_.end(), 0);
    ray_id_ = 1;
  }
  // Clip the ray to the grid box.
  double t0 = 0, t1 = max_range;
  const double bx0 = lo_.x(), by0 = lo_.y(), bx1 = lo_.x() + nx_ * cell_, by1 = lo_.y() + ny_ * cell_;
  for (int axis = 0; axis < 2; ++axis) {
    const double o = origin[axis], d = dir[axis];
    const double lo = axis == 0 ? bx0 : by0, hi = axis == 0 ? bx1 : by1;
    if (std::abs(d) < 1e-15) {
      if (o < lo || o > hi) return kInf;
    } else {
      double ta = (lo - o) / d, tb = (hi - o) / d;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
  }
  if (t0 > t1) return kInf;
  const Vec2 p = origin + t0 * dir;
  int ix = std::clamp(static_cast<int>(std::floor((p.x() - lo_.x()) * inv_cell_)), 0, nx_ - 1);
  int iy = std::clamp(static_cast<int>(std::floor((p.y() - lo_.y()) * inv_cell_)), 0, ny_ - 1);
  const int sx = dir.x() > 0 ? 1 : -1, sy = dir.y() > 0 ? 1 : -1;
  const double dtx = std::abs(dir.x()) > 1e-15 ? cell_ / std::abs(dir.x()) : kInf;
  const double dty = std::abs(dir.y()) > 1e-15 ? cell_ / std::abs(dir.y()) : kInf;
  const double nxb = lo_.x() + (ix + (sx > 0 ? 1 : 0)) * cell_;
  const double nyb = lo_.y() + (iy + (sy > 0 ? 1 : 0)) * cell_;
  double tmx = std::abs(dir.x()) > 1e-15 ? (nxb - origin.x()) / dir.x() : kInf;
  double tmy = std::abs(dir.y()) > 1e-15 ? (nyb - origin.y()) / dir.y() : kInf;
  double best = kInf;
  for (;;) {
    const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
    for (std::uint32_t k = start_[c], e = start_[c + 1]; k < e; ++k) {
      const std::uint32_t item = items_[k];
      if (mailbox_[item] == ray_id_) continue;
      mailbox_[item] = ray_id_;
      const double t = test_item(item, origin, dir);
      if (t < best) best = t;
    }
    const double t_exit = std::min(tmx, tmy);
    if (best <= t_exit || t_exit > t1) break;
    if (tmx < tmy) {
      ix += sx;
      tmx += dtx;
      if (ix < 0 || ix >= nx_) break;
    } else {
      iy += sy;
      tmy += dty;
      if (iy < 0 || iy >= ny_) break;
    }
  }
  return best <= max_range ? best : kInf;
}

bool RayCaster::any_within(const Vec2& p, double radius) const {
  if (nx_ == 0) return false;
  const int ix0 = std::max(0, static_cast<int>(std::floor((p.x() - radius - lo_.x()) * inv_cell_)));
  const int ix1 = std::min(nx_ - 1, static_cast<int>(std::floor((p.x() + radius - lo_.x()) * inv_cell_)));
  const int iy0 = std::max(0, static_cast<int>(std::floor((p.y() - radius - lo_.y()) * inv_cell_)));
  const int iy1 = std::min(ny_ - 1, static_cast<int>(std::floor((p.y() + radius - lo_.y()) * inv_cell_)));
  for (int iy = iy0; iy <= iy1; ++iy) {
    for (int ix = ix0; ix <= ix1; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
      for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
        const std::uint32_t item = items_[k];
        if (item < segments_.size()) {
          if (point_segment_distance(p, segments_[item].a, segments_[item].b) < radius) return true;
        } else {
          const CircleObstacle& ci = circles_[item - segments_.size()];
          if ((ci.center - p).norm() < radius + ci.radius_m) return true;
        }
      }
    }
  }
  return false;
}

}  // namespace magnav::sim
