#include "server/drivers/sim/geometry.h"

#include <algorithm>
#include <limits>

namespace magnav::sim {

PathLine::PathLine(std::vector<Vec2> points) : pts_(std::move(points)) {
  cum_.assign(pts_.size(), 0.0);
  for (std::size_t i = 1; i < pts_.size(); ++i) cum_[i] = cum_[i - 1] + (pts_[i] - pts_[i - 1]).norm();
}

std::size_t PathLine::segment_at(double s) const {
  if (pts_.size() < 2) return 0;
  auto it = std::upper_bound(cum_.begin(), cum_.end(), s);
  std::size_t i = it == cum_.begin() ? 0 : static_cast<std::size_t>(it - cum_.begin()) - 1;
  return std::min(i, pts_.size() - 2);
}

Vec2 PathLine::point(double s) const {
  if (pts_.empty()) return Vec2::Zero();
  if (pts_.size() == 1) return pts_[0];
  const std::size_t i = segment_at(s);
  const double len = cum_[i + 1] - cum_[i];
  const double t = len > 0 ? (s - cum_[i]) / len : 0.0;
  return pts_[i] + t * (pts_[i + 1] - pts_[i]);  // extrapolates linearly beyond the ends
}

double PathLine::heading(double s) const {
  if (pts_.size() < 2) return 0.0;
  const std::size_t i = segment_at(s);
  const Vec2 d = pts_[i + 1] - pts_[i];
  return std::atan2(d.y(), d.x());
}

PathLine::Projection PathLine::project(const Vec2& p, std::size_t first, std::size_t last,
                                      double s_lo, double s_hi) const {
  Projection best;
  if (pts_.size() < 2) return best;
  last = std::min(last, pts_.size() - 2);
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = first; i <= last; ++i) {
    if ((i + 2 < pts_.size() && cum_[i + 1] < s_lo) || (i > 0 && cum_[i] > s_hi)) continue;
    const Vec2 ab = pts_[i + 1] - pts_[i];
    const double l2 = ab.squaredNorm();
    double t = l2 > 0 ? (p - pts_[i]).dot(ab) / l2 : 0.0;
    // Extrapolate before the first and after the last point, clamp elsewhere.
    if (!(i == 0 && t < 0) && !(i == pts_.size() - 2 && t > 1)) t = std::clamp(t, 0.0, 1.0);
    const Vec2 q = pts_[i] + t * ab;
    const double d2 = (p - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      const double len = std::sqrt(l2);
      best.s = cum_[i] + t * len;
      const Vec2 u = len > 0 ? Vec2(ab / len) : Vec2(1, 0);
      const Vec2 r = p - q;
      best.lateral = u.x() * r.y() - u.y() * r.x() >= 0 ? std::sqrt(d2) : -std::sqrt(d2);
      best.segment = i;
    }
  }
  return best;
}

}  // namespace magnav::sim
