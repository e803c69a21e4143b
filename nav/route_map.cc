#include "nav/route_map.h"

#include <cmath>
#include <sstream>

namespace magnav::nav {

RouteMap::RouteMap(std::vector<RouteNode> nodes, double spacing_m)
    : nodes_(std::move(nodes)), spacing_m_(spacing_m) {}

std::optional<std::string> RouteMap::validate() const {
  auto fail = [](std::size_t i, const std::string& what) {
    std::ostringstream s;
    s << "node " << i << ": " << what;
    return std::optional<std::string>(s.str());
  };
  if (!(spacing_m_ > 0.0) || !std::isfinite(spacing_m_)) {
    return std::string("spacing_m must be finite and > 0");
  }
  if (nodes_.size() < 2) {
    return "a route needs at least 2 nodes, has " + std::to_string(nodes_.size());
  }
  constexpr double kTolerance = 1e-6;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const RouteNode& n = nodes_[i];
    if (!std::isfinite(n.d_m)) return fail(i, "d_m is not finite");
    if (!std::isfinite(n.theta_rad)) return fail(i, "theta_rad is not finite");
    if (!std::isfinite(n.bz_gauss)) return fail(i, "bz_gauss is not finite");
    if (!std::isfinite(n.theta_y_rad)) return fail(i, "theta_y_rad is not finite");
    if (!std::isfinite(n.x_m) || !std::isfinite(n.y_m)) return fail(i, "x_m/y_m is not finite");
    if (std::isinf(n.gl_m) || (std::isfinite(n.gl_m) && n.gl_m < 0.0)) {
      return fail(i, "gl_m must be >= 0 or NaN (absent)");
    }
    if (std::isinf(n.gr_m) || (std::isfinite(n.gr_m) && n.gr_m < 0.0)) {
      return fail(i, "gr_m must be >= 0 or NaN (absent)");
    }
    const double expected = static_cast<double>(i) * spacing_m_;
    if (std::abs(n.d_m - expected) > kTolerance) {
      std::ostringstream s;
      s << "d_m is " << n.d_m << ", expected " << expected << " (spacing " << spacing_m_
        << " m, d must start at 0 and increase monotonically)";
      return fail(i, s.str());
    }
  }
  return std::nullopt;
}

std::size_t RouteMap::nearest_index(double d_m) const {
  if (nodes_.empty() || !(d_m > 0.0)) return 0;  // also maps NaN to the first node
  const double k = std::round(d_m / spacing_m_);
  const double last = static_cast<double>(nodes_.size() - 1);
  return static_cast<std::size_t>(k < last ? k : last);
}

}  // namespace magnav::nav
