#include "server/drivers/sim/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>


#include "server/drivers/sim/geometry.h"
#include "server/drivers/sim/ray_kernels.h"

namespace magnav::sim {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Slack of the beam interval an item subtends [rad]: 17x the error bound of approx_atan2, far
// above the rounding of the beam directions; beams outside it cannot hit the item.
constexpr double kFanMarginRad = 2e-4;
// Items closer than this to the origin are tested on every beam of the fan.
constexpr double kFanNearAllM = 1e-6;
// Relative slack of the occlusion test (a beam whose z is <= near * (1 - slack) cannot be
// lowered by the item).
constexpr double kFanNearSlack = 1e-9;
}  // namespace

double approx_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (!(mx > 0)) return 0.0;
  const double q = mn / mx, q2 = q * q;
  double r = q * (0.9998660 + q2 * (-0.3302995 + q2 * (0.1801410 + q2 * (-0.0851330 + q2 * 0.0208351))));
  if (ay > ax) r = 0.5 * M_PI - r;
  if (x < 0) r = M_PI - r;
  return y < 0 ? -r : r;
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

  // The coarse grid of cast_fan: each item in every cell its bounding box overlaps.
  inv_fan_cell_ = 1.0 / fan_cell_;
  fnx_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) * inv_fan_cell_)));
  fny_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) * inv_fan_cell_)));
  std::vector<std::vector<std::uint32_t>> fcells(static_cast<std::size_t>(fnx_) * fny_);
  auto fx = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - lo_.x()) * inv_fan_cell_)), 0, fnx_ - 1);
  };
  auto fy = [&](double y) {
    return std::clamp(static_cast<int>(std::floor((y - lo_.y()) * inv_fan_cell_)), 0, fny_ - 1);
  };
  auto add_box = [&](double x0, double y0, double x1, double y1, std::uint32_t item) {
    for (int iy = fy(y0); iy <= fy(y1); ++iy) {
      for (int ix = fx(x0); ix <= fx(x1); ++ix) fcells[static_cast<std::size_t>(iy) * fnx_ + ix].push_back(item);
    }
  };
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment& sg = segments_[i];
    add_box(std::min(sg.a.x(), sg.b.x()), std::min(sg.a.y(), sg.b.y()), std::max(sg.a.x(), sg.b.x()),
            std::max(sg.a.y(), sg.b.y()), static_cast<std::uint32_t>(i));
  }
  for (std::size_t i = 0; i < circles_.size(); ++i) {
    const CircleObstacle& c = circles_[i];
    add_box(c.center.x() - c.radius_m, c.center.y() - c.radius_m, c.center.x() + c.radius_m,
            c.center.y() + c.radius_m, nseg + static_cast<std::uint32_t>(i));
  }
  fan_start_.assign(fcells.size() + 1, 0);
  for (std::size_t c = 0; c < fcells.size(); ++c) {
    fan_start_[c + 1] = fan_start_[c] + static_cast<std::uint32_t>(fcells[c].size());
  }
  fan_items_.reserve(fan_start_.back());
  for (const auto& c : fcells) fan_items_.insert(fan_items_.end(), c.begin(), c.end());
  fan_mark_.assign(segments_.size() + circles_.size(), 0);
}

namespace {

// One fan: beams [first, last] at bearings heading + angle_min + k * inc, unit directions dirs[k],
// a z-buffer z. segment() and circle() lower z[k] to the exact hit distance (<= max_range) on
// the beams the item can cover; the arithmetic per beam is that of ray_segment / ray_circle.
class FanSweep {
 public:
  FanSweep(const Vec2& o, double heading_rad, double angle_min_rad, double angle_increment_rad,
           int first, int last, const Vec2* dirs, double max_range, double* z)
      : o_(o), ch_(std::cos(heading_rad)), sh_(std::sin(heading_rad)), angle_min_(angle_min_rad),
        inv_inc_(1.0 / angle_increment_rad), margin_(kFanMarginRad * inv_inc_),
        a0_(angle_min_rad + (first - 1) * angle_increment_rad),
        a1_(angle_min_rad + (last + 1) * angle_increment_rad), first_(first), last_(last),
        dirs_(dirs), max_range_(max_range), z_(z) {}

  // near: a lower bound of the hit distance (the distance from the origin to the segment).
  void segment(const Vec2& a, const Vec2& b, double near) const {
    const double prune = near * (1.0 - kFanNearSlack);
    const Vec2 e = b - a;
    const Vec2 w = a - o_;
    const double wxe = w.x() * e.y() - w.y() * e.x();
    const Vec2* const dirs = dirs_;
    double* const z = z_;
    const double max_range = max_range_;
    auto one = [&](int i) {
      if (!(z[i] > prune)) return;
      const Vec2& d = dirs[i];
      const double den = d.x() * e.y() - d.y() * e.x();
      if (std::abs(den) < 1e-12) return;
      const double t = wxe / den;
      // (ray_segment's tests, t's first: all must hold, in any order)
      if (t < 0 || !(t < z[i] && t <= max_range)) return;
      if (ray_detail::unit_quotient(w.x() * d.y() - w.y() * d.x(), den)) z[i] = t;
    };
    auto run = [&](int i0, int i1) {
      int i = i0;
#if defined(__SSE2__)
      const ray_detail::SegmentPair pair(e, w, wxe, prune, max_range);
      for (; i + 1 <= i1; i += 2) {
        if (!pair.test(dirs + i, z + i)) {  // a beam too near the segment's end: one at a time
          one(i);
          one(i + 1);
        }
      }
#endif
      for (; i <= i1; ++i) one(i);
    };
    if (near < kFanNearAllM) {
      run(first_, last_);
      return;
    }
    // Sweep from one end to the other counter-clockwise. The origin is at least kFanNearAllM
    // from the segment, but it may lie on the segment's line extension: then the cross product's
    // sign is arbitrary and the interval is either the whole fan (slower, still exact) or nearly
    // empty plus the sweep's slack (the segment is seen edge-on, and the beams it can hit are
    // inside the slack).
    const double cr = (a.x() - o_.x()) * (b.y() - o_.y()) - (a.y() - o_.y()) * (b.x() - o_.x());
    const double lo = rel_bearing(cr >= 0 ? a : b);
    double hi = rel_bearing(cr >= 0 ? b : a);
    while (hi < lo) hi += 2.0 * M_PI;
    for_beams(lo, hi, run);
  }

  void circle(const Vec2& c, double r, double near) const {
    const Vec2 w = o_ - c;
    const double cc = w.squaredNorm() - r * r;
    double* const z = z_;
    if (cc <= 0) {  // origin inside: every beam hits at 0
      if (0.0 <= max_range_) {
        for (int i = first_; i <= last_; ++i) z[i] = std::min(z[i], 0.0);
      }
      return;
    }
    const double prune = near * (1.0 - kFanNearSlack);
    const Vec2* const dirs = dirs_;
    const double max_range = max_range_;
    auto run = [&](int i0, int i1) {
      int i = i0;
#if defined(__SSE2__)
      const ray_detail::CirclePair pair(w, cc, prune, max_range);
      for (; i + 1 <= i1; i += 2) pair.test(dirs + i, z + i);
#endif
      for (; i <= i1; ++i) {
        if (!(z[i] > prune)) continue;
        const double bb = w.dot(dirs[i]);
        const double disc = bb * bb - cc;
        if (disc < 0) continue;
        const double t = -bb - std::sqrt(disc);
        if (t >= 0 && t < z[i] && t <= max_range) z[i] = t;
      }
    };
    if (near < kFanNearAllM) {
      run(first_, last_);
      return;
    }
    const double dist = w.norm();
    const double mid = rel_bearing(c);
    // Half the angle the circle subtends: asin(r / dist) = atan2(r, sqrt(dist^2 - r^2)).
    const double half = approx_atan2(r, std::sqrt(std::max(0.0, dist * dist - r * r)));
    for_beams(mid - half, mid + half, run);
  }

 private:
  // Bearing of p seen from the origin, relative to the heading, in [-pi, pi].
  double rel_bearing(const Vec2& p) const {
    const double px = p.x() - o_.x(), py = p.y() - o_.y();
    return approx_atan2(-sh_ * px + ch_ * py, ch_ * px + sh_ * py);
  }
  // Calls f(i0, i1) for the beams within [lo, hi] (+- the margin), lo <= hi, modulo 2 pi.
  template <class F>
  void for_beams(double lo, double hi, F&& f) const {
    if (hi - lo >= 2.0 * M_PI) {
      f(first_, last_);
      return;
    }
    // Every turn k such that [lo, hi] + 2 pi k meets the fan's bearings [a0, a1].
    const int k0 = static_cast<int>(std::ceil((a0_ - hi) / (2.0 * M_PI)));
    const int k1 = static_cast<int>(std::floor((a1_ - lo) / (2.0 * M_PI)));
    for (int k = k0; k <= k1; ++k) {
      const double shift = 2.0 * M_PI * k;
      const double f0 = (lo + shift - angle_min_) * inv_inc_ - margin_;
      const double f1 = (hi + shift - angle_min_) * inv_inc_ + margin_;
      if (f1 < first_ || f0 > last_) continue;
      // (clamped as doubles first: f0, f1 may be far outside int for a very fine fan)
      const int i0 = f0 <= first_ ? first_ : static_cast<int>(std::ceil(f0));
      const int i1 = f1 >= last_ ? last_ : static_cast<int>(std::floor(f1));
      if (i0 <= i1) f(i0, i1);
    }
  }

  Vec2 o_;
  double ch_, sh_, angle_min_, inv_inc_, margin_, a0_, a1_;
  int first_, last_;
  const Vec2* dirs_;
  double max_range_;
  double* z_;
};

}  // namespace

void RayCaster::cast_fan(const Vec2& o, double heading_rad, double angle_min_rad,
                         double angle_increment_rad, int first, int last, const Vec2* dirs,
                         double max_range, double* z) const {
  if (first > last || fan_mark_.empty() || !(max_range >= 0)) return;
  if (++fan_id_ == 0) {
    std::fill(fan_mark_.begin(), fan_mark_.end(), 0);
    fan_id_ = 1;
  }
  const auto nseg = static_cast<std::uint32_t>(segments_.size());
  // 1. Gather the items of the coarse cells around the origin once, with their near distance.
  gathered_.clear();
  const double reach = std::min(max_range, 1e6);
  const int ix0 = std::max(0, static_cast<int>(std::floor((o.x() - reach - lo_.x()) * inv_fan_cell_)));
  const int ix1 = std::min(fnx_ - 1, static_cast<int>(std::floor((o.x() + reach - lo_.x()) * inv_fan_cell_)));
  const int iy0 = std::max(0, static_cast<int>(std::floor((o.y() - reach - lo_.y()) * inv_fan_cell_)));
  const int iy1 = std::min(fny_ - 1, static_cast<int>(std::floor((o.y() + reach - lo_.y()) * inv_fan_cell_)));
  for (int iy = iy0; iy <= iy1; ++iy) {
    for (int ix = ix0; ix <= ix1; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * fnx_ + ix;
      for (std::uint32_t k = fan_start_[c], e = fan_start_[c + 1]; k < e; ++k) {
        const std::uint32_t item = fan_items_[k];
        if (fan_mark_[item] == fan_id_) continue;
        fan_mark_[item] = fan_id_;
        double near;
        if (item < nseg) {
          near = point_segment_distance(o, segments_[item].a, segments_[item].b);
        } else {
          const CircleObstacle& ci = circles_[item - nseg];
          near = std::max(0.0, (ci.center - o).norm() - ci.radius_m);
        }
        if (near <= max_range) gathered_.push_back({item, near});
      }
    }
  }
  // 2. Near to far (1 m buckets), so that occluded items are mostly rejected per beam by one
  // comparison with the z-buffer.
  const auto nb = static_cast<std::size_t>(std::min(max_range, 4096.0)) + 2;
  bucket_start_.assign(nb + 1, 0);
  auto bucket = [&](double near) {
    return near < static_cast<double>(nb - 1) ? static_cast<std::size_t>(near) : nb - 1;
  };
  for (const Candidate& c : gathered_) ++bucket_start_[bucket(c.near) + 1];
  for (std::size_t b = 0; b < nb; ++b) bucket_start_[b + 1] += bucket_start_[b];
  ordered_.resize(gathered_.size());
  for (const Candidate& c : gathered_) ordered_[bucket_start_[bucket(c.near)]++] = c;

  // 3. Each item over the beams its angular extent covers.
  const FanSweep fan(o, heading_rad, angle_min_rad, angle_increment_rad, first, last, dirs, max_range, z);
  for (const Candidate& cand : ordered_) {
    if (cand.item < nseg) {
      fan.segment(segments_[cand.item].a, segments_[cand.item].b, cand.near);
    } else {
      const CircleObstacle& ci = circles_[cand.item - nseg];
      fan.circle(ci.center, ci.radius_m, cand.near);
    }
  }
}

void cast_fan_items(const Vec2& o, double heading_rad, double angle_min_rad,
                    double angle_increment_rad, int first, int last, const Vec2* dirs,
                    const Segment* segments, std::size_t segment_count,
                    const CircleObstacle* circles, std::size_t circle_count, double max_range,
                    double* z) {
  if (first > last || !(max_range >= 0)) return;
  const FanSweep fan(o, heading_rad, angle_min_rad, angle_increment_rad, first, last, dirs, max_range, z);
  // Near to far, so that e.g. the far sides of a vehicle are mostly rejected by the z-buffer.
  struct Item {
    double near;
    std::size_t index;  // < segment_count: segment, else circle index + segment_count
  };
  std::vector<Item> items;
  items.reserve(segment_count + circle_count);
  for (std::size_t i = 0; i < segment_count; ++i) {
    items.push_back({point_segment_distance(o, segments[i].a, segments[i].b), i});
  }
  for (std::size_t i = 0; i < circle_count; ++i) {
    items.push_back({std::max(0.0, (circles[i].center - o).norm() - circles[i].radius_m), segment_count + i});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.near < b.near || (a.near == b.near && a.index < b.index);
  });
  for (const Item& it : items) {
    if (it.near > max_range) break;
    if (it.index < segment_count) {
      fan.segment(segments[it.index].a, segments[it.index].b, it.near);
    } else {
      const CircleObstacle& c = circles[it.index - segment_count];
      fan.circle(c.center, c.radius_m, it.near);
    }
  }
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
