#include "server/drivers/sim/magnetic_field.h"

#include <algorithm>
#include <cmath>

namespace magnav::sim {

Vec3 dipole_field_gauss(const Vec3& m, const Vec3& r) {
  const double d2 = r.squaredNorm();
  if (d2 < 1e-8) return Vec3::Zero();  // at the dipole itself: undefined, never sampled
  const double d = std::sqrt(d2);
  const Vec3 u = r / d;
  return (kMu0Over4Pi * kGaussPerTesla / (d2 * d)) * (3.0 * m.dot(u) * u - m);
}

DipoleField::DipoleField(std::vector<Dipole> dipoles, double cutoff_gauss, double cell_m)
    : cell_(cell_m) {
  if (dipoles.empty()) return;
  // |B| <= 2 k |m| / r^3  ->  r_cut = cbrt(2 k |m| / cutoff)
  std::vector<double> radius;
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  for (const Dipole& d : dipoles) {
    const double r = std::cbrt(2.0 * kMu0Over4Pi * kGaussPerTesla * d.moment_am2.norm() / cutoff_gauss);
    if (r > 60.0) {
      far_.push_back(d);
      continue;
    }
    dipoles_.push_back(d);
    radius.push_back(r);
    xmin = std::min(xmin, d.position_m.x() - r);
    ymin = std::min(ymin, d.position_m.y() - r);
    xmax = std::max(xmax, d.position_m.x() + r);
    ymax = std::max(ymax, d.position_m.y() + r);
  }
  if (dipoles_.empty()) return;
  x0_ = xmin;
  y0_ = ymin;
  nx_ = std::max(1, static_cast<int>(std::ceil((xmax - xmin) / cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((ymax - ymin) / cell_)));
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(nx_) * ny_);
  for (std::size_t i = 0; i < dipoles_.size(); ++i) {
    const Vec3& p = dipoles_[i].position_m;
    const double r = radius[i];
    const int ix0 = std::max(0, static_cast<int>((p.x() - r - x0_) / cell_));
    const int ix1 = std::min(nx_ - 1, static_cast<int>((p.x() + r - x0_) / cell_));
    const int iy0 = std::max(0, static_cast<int>((p.y() - r - y0_) / cell_));
    const int iy1 = std::min(ny_ - 1, static_cast<int>((p.y() + r - y0_) / cell_));
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        cells[static_cast<std::size_t>(iy) * nx_ + ix].push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  start_.assign(cells.size() + 1, 0);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    start_[c + 1] = start_[c] + static_cast<std::uint32_t>(cells[c].size());
  }
  items_.reserve(start_.back());
  for (const auto& c : cells) items_.insert(items_.end(), c.begin(), c.end());
}

Vec3 DipoleField::field_gauss(const Vec3& p) const {
  Vec3 b = Vec3::Zero();
  for (const Dipole& d : far_) b += dipole_field_gauss(d.moment_am2, p - d.position_m);
  if (nx_ == 0) return b;
  const int ix = static_cast<int>(std::floor((p.x() - x0_) / cell_));
  const int iy = static_cast<int>(std::floor((p.y() - y0_) / cell_));
  if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return b;
  const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
  for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
    const Dipole& d = dipoles_[items_[k]];
    b += dipole_field_gauss(d.moment_am2, p - d.position_m);
  }
  return b;
}

}  // namespace magnav::sim
